"""The package version, declared once (``wmr_gym.__version__``, results configs)."""

VERSION = "0.1.0"
