"""What the project knows of pythonfmu 0.7's binary: the layout of its C++ logger.

A leaf (no imports), shared by the FMI 2.0 kit that reads the logger (:mod:`fmus.fmi`) and the
builder that checks the binary it ships against it (:mod:`fmus.builder.binary`), so that the
builder imports no FMU wrapper module.
"""

__all__ = ["LOGGER_LAYOUT"]

LOGGER_LAYOUT = {"debug_logging": 0x08, "instance_name": 0x10, "categories": 0x30, "callbacks": 0x48}
"""Byte offsets in pythonfmu 0.7's C++ ``Fmi2Logger``, whose address the slave receives as the
keyword ``logger``: its ``debugLogging_`` flag, the ``std::string`` instance name, the
``std::vector<std::string>`` of categories and the host's ``const fmi2CallbackFunctions*``.
:mod:`fmus.builder.binary` checks them against the machine code of the binary it ships."""
