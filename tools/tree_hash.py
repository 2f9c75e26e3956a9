"""Print a short sha256 over files and folder trees (paths and contents), for set-up stamps.

Usage: python tools/tree_hash.py [--skip DIR ...] PATH [PATH ...]
Folders given with --skip (and everything under them) are left out. Caches and build by-products (__pycache__, *.pyc, *.egg-info, .pytest_cache) are left out, so
running the tests does not invalidate a stamp. A missing path hashes as missing.
"""
import hashlib
import os
import sys

SKIP_DIRS = {"__pycache__", ".pytest_cache", ".mypy_cache", ".hypothesis"}
SKIP_SUFFIXES = (".pyc", ".pyo", ".swp")


def _walk(path, skip):
    """Yield the files under `path` (itself if a file), sorted, skipping caches and `skip`."""
    if os.path.isfile(path):
        yield path
        return
    for base, dirs, files in os.walk(path):
        dirs[:] = sorted(
            d for d in dirs
            if d not in SKIP_DIRS and not d.endswith(".egg-info")
            and os.path.normpath(os.path.join(base, d)) not in skip
        )
        for name in sorted(files):
            if not name.endswith(SKIP_SUFFIXES):
                yield os.path.join(base, name)


def tree_hash(paths, skip=()):
    """Return the first 32 hex digits of a sha256 over the given paths, less the `skip` folders."""
    skip = {os.path.normpath(s) for s in skip}
    digest = hashlib.sha256()
    for path in paths:
        if not os.path.exists(path):
            digest.update(b"missing:" + path.encode() + b"\0")
            continue
        for file_path in _walk(path, skip):
            digest.update(file_path.encode() + b"\0")
            if os.path.islink(file_path):
                digest.update(b"link:" + os.readlink(file_path).encode() + b"\0")
                continue
            with open(file_path, "rb") as handle:
                digest.update(hashlib.sha256(handle.read()).digest())
    return digest.hexdigest()[:32]


def main(argv):
    """Parse `[--skip DIR ...] PATH ...` and print the hash."""
    skip, paths = [], []
    args = iter(argv)
    for arg in args:
        if arg == "--skip":
            skip.append(next(args, ""))
        else:
            paths.append(arg)
    if not paths:
        sys.exit("usage: tree_hash.py [--skip DIR ...] PATH [PATH ...]")
    print(tree_hash(paths, skip))


if __name__ == "__main__":
    main(sys.argv[1:])
