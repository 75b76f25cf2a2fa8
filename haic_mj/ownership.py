"""Who may write a results directory, and how it is replaced without losing anything.

* :func:`default_out` — ``results/<scenario name>``, checked to lie in ``results/``: the
  one place a name becomes a results directory;
* :func:`check_out` — whether a run may write ``--out``: a new directory (its parent a
  writable directory), an empty one, or haic-mj results with ``--overwrite``; never a
  file, a folder of other things, or the working directory;
* :class:`Lock` — ``.<name>.lock`` beside the directory, holding the writer's pid: a
  second run into the same directory is refused while the first lives; a lock whose pid
  is dead (a killed run) is taken over;
* :func:`swap_in` — put a finished (or interrupted) temporary sibling in place of the
  old results: the files a run writes (:data:`OWNED`) are replaced, every other entry (a
  user's ``notes.txt``, ``figures/``) is moved into the new directory, nothing else is
  deleted;
* :func:`private_to_umask` — ``mkstemp``/``mkdtemp`` create 0600/0700; results follow
  the umask like every other file.

File-system work only; imports nothing of haic_mj but :class:`ScenarioError` and the
name rule (:mod:`haic_mj.scenario.limits`).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

from haic_mj.scenario.errors import ScenarioError
from haic_mj.scenario.limits import MAX_NAME_BYTES, NAME_RULE, name_problem

#: The entries a run writes into its results directory; everything else is the user's.
OWNED = (
    "runs.csv",
    "summary.json",
    "timing.csv",
    "events.csv",
    "record.npz",
    "scenario.yaml",
    "parts",
    "recording.rrd",
    "errors.log",
)

#: How the command line names the options in its error lines; the Python API passes its
#: own names. ``prefix`` goes before the executor's option names (``--executor``).
CLI_NAMES = {"out": "--out", "overwrite": "--overwrite", "force": "--force",
             "workers": "--workers", "prefix": "--"}  # fmt: skip
API_NAMES = {"out": "out:", "overwrite": "overwrite=True", "force": "force=True",
             "workers": "workers", "prefix": ""}  # fmt: skip


def is_results(path: Path) -> bool:
    """True for a directory that haic-mj run wrote: summary.json (ours) and scenario.yaml."""
    summary, source = path / "summary.json", path / "scenario.yaml"
    if not (summary.is_file() and source.is_file()):
        return False
    try:
        with open(summary, "rb") as f:
            return b'"haic_mj_version"' in f.read(200)
    except OSError:
        return False


#: Where a run without ``--out`` (``out=None``) writes: ``results/<scenario name>``.
RESULTS_ROOT = Path("results")


def default_out(name: str, root: Path = RESULTS_ROOT) -> Path:
    """``root/name``, the results directory of a scenario run without ``--out``.

    The scenario's name is refused at its key when it could be a path (the loader); this
    is the check that holds whatever a name's origin: the directory, resolved, is a
    child of ``root``, resolved.

    Raises:
        ScenarioError: a name that is not one file name, or that leads out of ``root``.
    """
    out = Path(root) / name
    problem = name_problem(name)
    if problem is not None:
        raise ScenarioError(f"scenario name {name!r}: {problem}, so it cannot name a results "
                            f"directory in {root}/; allowed: {NAME_RULE}")  # fmt: skip
    if out.resolve().parent != Path(root).resolve():
        raise ScenarioError(f"{out}: a link out of {root}/; not writing through it (give "
                            "--out, or remove the link)")  # fmt: skip
    return out


def check_out(out: Path, overwrite: bool, names: dict[str, str] = CLI_NAMES) -> None:
    """Refuse an ``out`` that a run must not write.

    Raises:
        ScenarioError: one line naming the flag, the path and what is allowed.
    """
    flag, over = names["out"], names["overwrite"]
    here = Path.cwd().resolve()
    target = Path(out).resolve()
    if target == here or target in here.parents:
        raise ScenarioError(
            f"{flag} {out}: is the working directory or above it; give a new directory"
        )
    if len(target.name.encode()) > MAX_NAME_BYTES:  # a lock, a sibling: NAME plus 18 bytes
        raise ScenarioError(f"{flag} {out}: its name is {len(target.name.encode())} bytes "
                            f"long; at most {MAX_NAME_BYTES} allowed")  # fmt: skip
    parent = target.parent
    while not parent.exists():  # the nearest existing ancestor gets the new folders
        parent = parent.parent
    if not parent.is_dir():
        raise ScenarioError(f"{flag} {out}: {parent} is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ScenarioError(f"{flag} {out}: cannot write in {parent} (permission denied)")
    holder = _holder(lock_path(out))
    if holder is not None and _alive(holder):
        raise _busy(out, holder, names)
    if not (out.exists() or out.is_symlink()):
        return
    if out.is_symlink() or not out.is_dir():
        raise ScenarioError(f"{flag} {out}: exists and is not a directory; give a new directory")
    if not any(out.iterdir()):
        return
    if not is_results(out):
        raise ScenarioError(
            f"{flag} {out}: a non-empty directory that is not haic-mj results; not writing "
            "into it (give a new directory)"
        )
    if not overwrite:
        raise ScenarioError(
            f"{flag} {out}: holds results already; give {over} to replace them (files the "
            "run did not write are kept), or another directory"
        )


def lock_path(out: Path) -> Path:
    """``.<name>.lock`` beside ``out`` (``out`` made absolute, so ``.`` has a name)."""
    path = Path(os.path.abspath(out))
    return path.parent / f".{path.name}.lock"


def _holder(path: Path) -> int | None:
    try:
        return int(path.read_text().strip())
    except (OSError, ValueError, UnicodeDecodeError):
        return None


def _busy(out: Path, holder: int, names: dict[str, str]) -> Exception:
    return ScenarioError(
        f"{names['out']} {out}: another haic-mj run (pid {holder}) is writing it "
        f"({lock_path(out)}); wait for it, or give another directory"
    )


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return False  # this process: a writer it abandoned (a script, a test)
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class Lock:
    """``.<name>.lock`` beside ``out`` with the writer's pid, created atomically (a link)."""

    def __init__(self, out: Path, names: dict[str, str] = CLI_NAMES):
        self.path = lock_path(out)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f"{self.path.name}.", dir=self.path.parent)
        try:
            os.write(fd, f"{os.getpid()}\n".encode())
            os.close(fd)
            for _ in range(3):
                try:
                    os.link(tmp, self.path)
                    return
                except FileExistsError:
                    holder = _holder(self.path)
                    if holder is not None and _alive(holder):
                        raise _busy(out, holder, names) from None
                    stale = self.path.with_name(f"{self.path.name}.stale.{os.getpid()}")
                    with contextlib.suppress(FileNotFoundError):
                        os.rename(self.path, stale)
                        stale.unlink()
            raise ScenarioError(f"{names['out']} {out}: could not take the lock {self.path}")
        finally:
            Path(tmp).unlink(missing_ok=True)

    def release(self) -> None:
        if _holder(self.path) == os.getpid():
            self.path.unlink(missing_ok=True)


def private_to_umask(path: Path, directory: bool = False) -> None:
    """Give a mkstemp file (0600) or mkdtemp folder (0700) the mode the umask asks for."""
    mask = os.umask(0o022)  # the umask is read by setting it: put it back at once
    os.umask(mask)
    os.chmod(path, (0o777 if directory else 0o666) & ~mask)


def swap_in(new: Path, out: Path) -> None:
    """Put ``new`` (a finished sibling) at ``out``, keeping every entry not in :data:`OWNED`.

    The old directory is renamed aside, ``new`` renamed into place, the old one's other
    entries (a user's files, ``figures/``) moved into it, then the old one — holding only
    what a run wrote — is deleted. An empty ``out`` is simply replaced.
    """
    if not out.exists():
        os.rename(new, out)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
    os.rename(out, old / "d")
    os.rename(new, out)
    for entry in sorted((old / "d").iterdir()):
        if entry.name not in OWNED and not (out / entry.name).exists():
            os.rename(entry, out / entry.name)
    shutil.rmtree(old, ignore_errors=True)
