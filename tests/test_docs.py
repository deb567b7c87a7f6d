"""The docs as a reference: the README's layer sentence is what tests/test_layers.py enforces,
INTERFACES.md has one section per subpackage, every model-document reference points at the
docs/MODEL.md that exists, and no issue numbers sit in code or docs."""

from __future__ import annotations

import re
from pathlib import Path

from test_layers import INDEPENDENT, LAYERS

ROOT = Path(__file__).resolve().parents[1]
SKIP = {".venv", ".git", "build", "__pycache__", "runs", "results", ".pytest_cache", ".ruff_cache"}


def _files(*suffixes: str) -> list[Path]:
    return [p for p in ROOT.rglob("*") if p.suffix in suffixes and p.is_file()
            and not SKIP & set(p.relative_to(ROOT).parts) and "egg-info" not in str(p)]


def _layer_sentence(text: str) -> str:
    m = re.search(r"Dependencies point one way: (.*?) \(", " ".join(text.split()))
    assert m, "no 'Dependencies point one way: ...' sentence"
    return m.group(1)


def _order_from_test() -> str:
    ranks: dict[int, list[str]] = {}
    for name, rank in LAYERS.items():
        if name != "util":
            ranks.setdefault(rank, []).append(name)
    assert all(set(group) <= {a for pair in INDEPENDENT for a in pair} for group in ranks.values()
               if len(group) > 1), "layers of one rank that may import each other"
    return " <- ".join(" | ".join(f"`{n}`" for n in ranks[r]) for r in sorted(ranks))


def test_the_readme_and_interfaces_layer_sentences_are_what_the_layer_test_enforces() -> None:
    expected = _order_from_test()
    assert _layer_sentence((ROOT / "README.md").read_text()) == expected
    assert _layer_sentence((ROOT / "docs" / "INTERFACES.md").read_text()) == expected


def test_interfaces_has_one_section_per_subpackage() -> None:
    text = (ROOT / "docs" / "INTERFACES.md").read_text()
    sections = re.findall(r"^## .*?\(`(octarm_gym(?:\.\w+)?)`", text, flags=re.M)
    wanted = ["octarm_gym"] + [f"octarm_gym.{n}" for n in LAYERS if n != "util"]
    assert sorted(sections) == sorted(wanted), sections
    assert not re.search(r"^#+ .*\b(issue|addition)", text, flags=re.M | re.I)


def test_every_model_document_reference_points_at_docs_model_md() -> None:
    doc = ROOT / "docs" / "MODEL.md"
    sections = set(re.findall(r"^## (\d+)\. ", doc.read_text(), flags=re.M))
    assert {"1", "2", "3", "4", "5", "6"} <= sections
    for path in _files(".py", ".md", ".yaml", ".yml"):
        if path in (doc, Path(__file__).resolve()):
            continue
        text = path.read_text(errors="replace")
        in_docs = path.parent == doc.parent
        for m in re.finditer(r"(docs/)?MODEL\.md`?(?: (?:section |§)?(\d+))?", text):
            where = f"{path.relative_to(ROOT)}: {m.group(0)}"
            assert in_docs or m.group(1), where  # outside docs/, the path from the root
            assert m.group(2) is None or m.group(2) in sections, where


def test_no_issue_numbers_in_code_or_docs() -> None:
    pattern = re.compile(r"\bissues?[ -]#?\d+|\bhelpers? \d+\b", re.I)
    hits = []
    for path in _files(".py", ".md", ".yaml", ".yml", ".toml"):
        if path.name == "test_docs.py":
            continue
        for i, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if pattern.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert hits == []
