"""``python -m contactmip.app.precompile``: compile and cache the branch and bound's numba kernels
(:func:`contactmip.mip.bnb.warmup.compile_kernels`), once, ahead of any solve (``make install``)."""
from __future__ import annotations

import sys

from contactmip.mip.bnb.warmup import compile_kernels


def main() -> int:
    done = compile_kernels()
    print(f"contactmip.mip kernels compiled and cached in {done.seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
