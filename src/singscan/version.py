"""The version of singscan (also ``singscan.__version__``): a ground module,
so that any module can name the version without importing the package."""

__version__ = "0.1.0"
