"""Type stubs of the Rust extension module ``proprio_safe._core``."""

__version__: str
