"""Search spaces of ``octarm tune``, one per algorithm (``<algo>.yaml``)."""
