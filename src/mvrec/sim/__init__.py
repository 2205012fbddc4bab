"""sim layer (DESIGN §2)."""

__all__: list[str] = []
