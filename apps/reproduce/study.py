"""The base of the study configs' schemas (``configs/reproduce/<study>.yaml``)."""

from __future__ import annotations

from pydantic import NonNegativeInt, PositiveInt

from octarm_gym.schema import Schema

__all__ = ["StudyBase"]


class StudyBase(Schema):
    """What every study config names: the env, the control rate and the seed; each study's
    schema adds its own keys."""

    env_id: str
    control_hz: PositiveInt
    seed: NonNegativeInt
