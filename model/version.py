"""The version of ccgame: ``pyproject.toml`` reads it (``[tool.setuptools.dynamic]``), ``ccgame.__version__``
and ``ccgame --version`` show it.  It lives in the lowest package so that every layer can read it
without importing upwards."""

__all__ = ["__version__"]

__version__ = "0.1.0"
