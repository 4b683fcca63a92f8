"""Every typed error of every package sits under contactmip.errors.ContactMipError."""
import importlib
import inspect

import pytest

from contactmip.errors import ContactMipError

PACKAGES = ["mip", "geometry", "contact", "footsteps", "uav", "lvis"]


@pytest.mark.parametrize("package", PACKAGES)
def test_every_error_class_has_the_common_root(package):
    module = importlib.import_module(f"contactmip.{package}.errors")
    classes = [c for _, c in inspect.getmembers(module, inspect.isclass)
               if issubclass(c, BaseException) and c.__module__ == module.__name__]
    assert classes, f"contactmip.{package}.errors defines no error class"
    outside = [c.__name__ for c in classes if not issubclass(c, ContactMipError)]
    assert not outside, f"{package}: {outside} do not derive from ContactMipError"
