"""The core: what every layer shares and nothing above it may change.

Errors and exit statuses, the shared symbols, the controller's interface, text escaping, the
symbolic time budget, templating, the C build cache, atomic writes and JSON numbers, the
paper's constants and the version.  It imports no other layer.
"""

__all__: list[str] = []
