"""The version of ccgame, read by ``pyproject.toml`` (``[tool.setuptools.dynamic]``) and ``ccgame --version``."""

__all__ = ["__version__"]

__version__ = "0.1.0"
