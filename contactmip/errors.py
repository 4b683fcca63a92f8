"""The root of every typed error contactmip raises.

Each package keeps its own errors module (``contactmip.<package>.errors``); every class there
derives from :class:`ContactMipError`, so a caller (or the command line) can catch all of them
at once and still tell a bad input (``ValueError`` subclasses) from a failed computation
(``RuntimeError`` subclasses).
"""


class ContactMipError(Exception):
    """Base class of every error contactmip raises on purpose."""


class InputError(ContactMipError, ValueError):
    """A value, option or file given by the caller is unusable; the message names it and says
    what would be accepted."""
