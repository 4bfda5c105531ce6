"""What every plan shares: its base class, JSON schema helpers, range checks, runs."""

__all__: list[str] = []
