"""ccgame's solving side: best responses, equilibria, certificates and the CLI."""

__all__: list[str] = []
