"""A fresh virtual environment that sees this interpreter's installed packages.

The example-plugin tests and CI's wheel step install one package into a new venv and take
haic-mj's dependencies (numpy, mujoco, rerun, ...) from the interpreter that runs them, to
avoid a second download of several hundred MB. ``python -m venv --system-site-packages``
does that only when this interpreter is the system's: inside a venv — how most people
install Python packages — the child's "system" site is the *base* interpreter's, where
none of the dependencies are. So the child gets a ``.pth`` file instead, which adds this
interpreter's site directories (``site.getsitepackages()`` and, when enabled, the user
site) behind its own, with ``site.addsitedir`` so that their ``.pth`` files run too. That
works the same from a venv, a conda environment or a system Python.

Used as a module (:func:`make`) by tests/test_examples.py and as a script by .ci/run::

    python tests/child_venv.py DIR [--with-pip]   # prints DIR's interpreter
"""

from __future__ import annotations

import argparse
import os
import site
import subprocess
import sys
from pathlib import Path


def parent_site_dirs() -> list[str]:
    """This interpreter's site directories, in its own order, existing ones only."""
    dirs = list(site.getsitepackages())
    if site.ENABLE_USER_SITE:
        dirs.append(site.getusersitepackages())
    return [d for d in dict.fromkeys(dirs) if os.path.isdir(d)]


def make(root: Path, with_pip: bool = False) -> Path:
    """Create a venv at ``root`` that sees this interpreter's packages; return its python."""
    args = [sys.executable, "-m", "venv", str(root)]
    subprocess.run(args if with_pip else [*args, "--without-pip"], check=True)
    python = root / ("Scripts" if os.name == "nt" else "bin") / "python"
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
        capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    lines = [f"import site; site.addsitedir({d!r})" for d in parent_site_dirs()]
    (Path(purelib) / "_haic_mj_parent_site.pth").write_text("\n".join(lines) + "\n")
    return python


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=Path)
    parser.add_argument("--with-pip", action="store_true", help="give the venv its own pip")
    args = parser.parse_args(argv)
    print(make(args.dir, with_pip=args.with_pip))
    return 0


if __name__ == "__main__":
    sys.exit(main())
