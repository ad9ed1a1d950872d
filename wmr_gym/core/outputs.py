"""Output folders that never lose a user's files.

Every folder that a wmr-gym script writes as a whole (a report, an evaluation)
holds a manifest, :data:`MANIFEST`, naming what kind of output it is and every
file in it. The rules:

* :func:`check_output_dir` runs before any work: the target is a new or empty
  folder, or one of our outputs of the same kind that holds only the files
  its manifest lists. Anything else (a file, a folder of the user's, an
  output with files added by hand) is refused, naming the first such file.
* :func:`replace_output_dir` builds the new output in a temporary folder
  beside the target and swaps it in by two renames; if anything fails, the
  old output is where it was. What runs that were killed (``SIGKILL``) leave
  beside the target is recognised by its manifest or name and owner's process
  id and undone by :func:`clean_stale_temporaries`, which every later
  :func:`check_output_dir` of the same target runs first, whatever the run
  does next (even if it is refused): a temporary folder goes, and an old
  output moved aside by a run killed between the two renames comes back.
* :func:`atomic_write_text` replaces one file through a temporary file and
  :func:`os.replace`.

What an output records of where it came from: :func:`portable_path` (paths
relative to the working directory, never this machine's absolute ones) and
:func:`software_versions`.
"""

from __future__ import annotations

import contextlib
import datetime
import importlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

__all__ = ["MANIFEST", "check_output_dir", "replace_output_dir", "atomic_write_text",
           "check_benchmark_file", "write_benchmark_results", "BENCHMARK_KEY",
           "add_results_option", "check_results_option", "save_results_option",
           "atomic_path", "clean_stale_temporaries", "portable_path", "software_versions"]

#: The manifest of an output folder (JSON: ``kind``, ``files``, ``pid``).
MANIFEST = ".wmr-gym-output.json"

_TMP = ".tmp-"
_OLD = ".old-"


def _read_manifest(folder: Path) -> dict[str, Any] | None:
    try:
        data = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("files"), list) else None


def _listing(folder: Path) -> list[str]:
    """Files below ``folder``, relative, the manifest excluded."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*")
                  if p.is_file() or p.is_symlink()
                  if p.name != MANIFEST or p.parent != folder)


def check_output_dir(path: str | Path, kind: str, what: str = "--out") -> Path:
    """Check that ``path`` may receive an output of ``kind``; returns it resolved.

    It first undoes what killed runs left beside ``path``
    (:func:`clean_stale_temporaries`): an old output moved aside comes back
    before it is checked.

    Raises
    ------
    ValueError
        If ``path`` is a file, a folder that is not an output of ``kind``, or
        one with files that its manifest does not list (named in the message).
    """
    out = Path(path).resolve()
    if out.parent.is_dir():
        clean_stale_temporaries(out)
    return _check_target(out, kind, what)


def _check_target(out: Path, kind: str, what: str) -> Path:
    """:func:`check_output_dir`'s rule, on the resolved ``out``, without the clean-up."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"{what}: {out} is a file, not a folder")
    if out.is_dir():
        present = _listing(out)
        if present:
            manifest = _read_manifest(out)
            if manifest is None or manifest.get("kind") != kind:
                raise ValueError(f"{what}: {out} holds files that wmr-gym did not write "
                                 f"(e.g. {present[0]!r}); choose a new or empty folder")
            extra = sorted(set(present) - set(manifest["files"]))
            if extra:
                raise ValueError(f"{what}: {out} holds {extra[0]!r}, which is not part of the "
                                 f"{kind} written there; move it away or choose another folder")
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK):
        raise ValueError(f"{what}: {parent} is not writable")
    return out


def _alive(pid: Any) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _old_owner(old: Path, out: Path) -> int | None:
    """The process id in an old-output placeholder's name (``.NAME.old-PID-...``)."""
    pid = old.name[len(f".{out.name}{_OLD}"):].split("-")[0]
    return int(pid) if pid.isdigit() else None


def clean_stale_temporaries(out: Path) -> list[Path]:
    """Undo what killed runs left beside ``out``; returns the paths handled.

    Temporary folders that are ours (they hold a manifest) and whose owner
    process is gone are removed. Old-output placeholders whose owner is gone
    are removed when empty; one that holds an output goes back to ``out`` if
    ``out`` is missing (the run was killed between the two renames), and is
    removed otherwise.
    """
    removed = []
    for tmp in out.parent.glob(f".{out.name}{_TMP}*"):
        manifest = _read_manifest(tmp)
        if tmp.is_dir() and manifest is not None and not _alive(manifest.get("pid")):
            shutil.rmtree(tmp, ignore_errors=True)
            removed.append(tmp)
    for old in sorted(out.parent.glob(f".{out.name}{_OLD}*")):
        if not old.is_dir() or _alive(_old_owner(old, out)):  # a live run's swap
            continue
        if not any(old.iterdir()):  # an empty placeholder
            old.rmdir()
        elif _read_manifest(old) is None:
            continue  # not an output of ours: left alone
        elif out.exists():
            shutil.rmtree(old, ignore_errors=True)
        else:  # killed between the two renames: the old output goes back
            os.replace(old, out)
        removed.append(old)
    return removed


def _write_manifest(folder: Path, kind: str, pid: int) -> None:
    data = {"kind": kind, "files": _listing(folder), "pid": pid,
            "written_by": "wmr-gym (delete the folder as a whole)"}
    (folder / MANIFEST).write_text(json.dumps(data, indent=1))


def replace_output_dir(path: str | Path, kind: str, write: Callable[[Path], Any]) -> Any:
    """Call ``write(folder)`` on a new temporary folder and swap it in for ``path``.

    ``path`` must pass :func:`check_output_dir` (checked again here). The old
    output survives any failure of ``write`` or of the swap. Returns what
    ``write`` returns.
    """
    out = check_output_dir(path, kind)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}{_TMP}", dir=out.parent))
    try:
        _write_manifest(tmp, kind, os.getpid())  # marks the temporary folder as ours
        result = write(tmp)
        _write_manifest(tmp, kind, 0)
        _check_target(out, kind, "--out")  # nothing of the user's appeared meanwhile
        old = None
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}{_OLD}{os.getpid()}-",
                                        dir=out.parent))
            try:
                os.replace(out, old)  # old is empty: the rename replaces it
            except BaseException:
                old.rmdir()
                raise
        try:
            _as_created(tmp, 0o777)
            os.replace(tmp, out)
        except BaseException:
            if old is not None:
                os.replace(old, out)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return result


def _as_created(path: Path, mode: int) -> None:
    """Give ``path`` the permissions that creating it in place would have (``mode`` less
    the umask): ``tempfile`` makes its files and folders readable by their owner only."""
    umask = os.umask(0)
    os.umask(umask)
    path.chmod(mode & ~umask)


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str = "") -> Iterator[Path]:
    """A temporary path beside ``path`` (ending in ``suffix``) that replaces
    ``path`` when the block ends without an error, and is removed otherwise."""
    target = Path(path)
    fd, name = tempfile.mkstemp(prefix=f".{target.name}{_TMP}", suffix=suffix,
                                dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        _as_created(tmp, 0o666)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_text(path: str | Path, text: str) -> None:
    """Replace the file ``path`` by ``text`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def portable_path(path: str | Path) -> str:
    """``path`` relative to the working directory when it lies below it (what a
    committed file may hold), else as given."""
    rel = os.path.relpath(os.path.abspath(path))
    return str(path) if rel.startswith("..") else rel


def software_versions() -> dict[str, str]:
    """Versions of the software that makes the numbers (torch, SB3 and
    onnxruntime where installed, Ray where this process uses it) and the CPU model."""
    import gymnasium
    import numba
    import numpy as np

    from wmr_gym.core.version import VERSION

    out = {"wmr_gym": VERSION, "python": platform.python_version(),
           "numpy": np.__version__, "numba": numba.__version__,
           "gymnasium": gymnasium.__version__}
    for name in ("torch", "stable_baselines3", "onnxruntime"):
        try:
            out[name] = importlib.import_module(name).__version__
        except ImportError:
            pass
    if "ray" in sys.modules:  # imported by a sweep: never imported here (seconds) for this
        out["ray"] = sys.modules["ray"].__version__
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    out["cpu"] = cpu
    out.update(code_paths())
    return out


def code_paths() -> dict[str, str]:
    """The code paths the CPU selects (docs/reproducibility.md): numpy's enabled
    SIMD dispatch targets (``X86_V3`` is AVX2 + FMA, ``X86_V4`` AVX-512) and the
    CPU numba compiles for (``host`` unless ``NUMBA_CPU_NAME`` names one)."""
    import numba

    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
        simd = " ".join(t for t in __cpu_dispatch__ if __cpu_features__.get(t)) or "baseline"
    except ImportError:  # numpy < 2: no such names; say so rather than guess
        simd = "unknown"
    return {"numpy_simd": simd, "numba_cpu": numba.config.CPU_NAME or "host"}


#: The key every benchmark results file carries (what :func:`write_benchmark_results` wrote).
BENCHMARK_KEY = "benchmark"


def check_benchmark_file(path: str | Path, option: str = "--json") -> Path:
    """``path`` if a benchmark may write its results there: a new file in an existing
    folder, or a results file a benchmark wrote before; else ``ValueError`` naming
    ``option`` (a file it did not write is never overwritten)."""
    path = Path(path)
    if not path.parent.is_dir():
        raise ValueError(f"{option}: no folder {path.parent}")
    if path.exists():
        try:
            data = json.loads(path.read_text())
            ours = isinstance(data, dict) and BENCHMARK_KEY in data
        except (OSError, ValueError, UnicodeDecodeError):
            ours = False
        if not ours:
            raise ValueError(f"{option}: {path} is not a benchmark results file; not "
                             "overwritten")
    return path


def write_benchmark_results(path: str | Path, name: str, command: str,
                            results: list[dict[str, Any]]) -> None:
    """Write a benchmark's results atomically as JSON with the commit, the date, the
    machine's CPU and code paths and the software versions (docs/performance.md is
    generated from these files)."""
    try:
        where = Path(path).parent
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=30, cwd=where)
        commit = head.stdout.strip() or "unknown"
        changed = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no",
                                  "--", ":(top,exclude)benchmarks/results",
                                  ":(top,exclude)docs/performance.md"],
                                 capture_output=True, text=True, timeout=30, cwd=where)
        if commit != "unknown" and changed.stdout.strip():
            commit += "+uncommitted changes"
    except (OSError, subprocess.SubprocessError):
        commit = "unknown"
    record = {BENCHMARK_KEY: name, "command": command, "commit": commit,
              "date": datetime.date.today().isoformat(), "versions": software_versions(),
              "cores": os.cpu_count(), "results": results}
    atomic_write_text(path, json.dumps(record, indent=1) + "\n")



def add_results_option(parser: Any, name: str) -> None:
    """A benchmark script's ``--json FILE`` option (its results file)."""
    parser.add_argument("--json", type=Path, metavar="FILE", help="also write the results to "
                        f"FILE (e.g. benchmarks/results/{name}.json)")


def check_results_option(parser: Any, args: Any) -> None:
    """Refuse ``--json`` (a parser error, before any work) where
    :func:`check_benchmark_file` would."""
    try:
        if args.json is not None:
            check_benchmark_file(args.json)
    except ValueError as exc:
        parser.error(str(exc))


def save_results_option(args: Any, name: str, records: list[dict[str, Any]]) -> None:
    """Write ``records`` to the script's ``--json`` file, if one was given."""
    if args.json is not None:
        command = " ".join([f"python benchmarks/{name}.py", *sys.argv[1:]])
        write_benchmark_results(args.json, name, command, records)
        print(f"results written to {args.json}")
