"""Disk checks and atomic writes of a case: a full disk or an unwritable folder is one line naming the path."""
import errno
import os
import shutil
import tempfile

import numpy as np

import case_io


class EnvironmentProblem(Exception):
    """A full disk, a folder that cannot be written or a corrupt saved fill: one line naming the
    path and the remedy (exit status 1)."""


SPACE_MARGIN = 1 << 20       # bytes left free beyond a write's expected size (and the least free space)


def nearest_folder(path):
    """The nearest existing ancestor of path (path itself if it exists)."""
    parent = os.path.abspath(path)
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    return parent


def check_space(path, nbytes, option):
    """EnvironmentProblem unless the file system of `path` has nbytes (expected size, bytes) plus a
    margin (the larger of SPACE_MARGIN and 10 %) free: a write that would fill the disk fails
    before it starts, not half-way."""
    need = nbytes + max(SPACE_MARGIN, nbytes // 10)
    free = shutil.disk_usage(nearest_folder(path)).free
    if free < need:
        raise EnvironmentProblem(f"{option} {path}: disk full ({free} bytes free, {need} needed): free space "
                                 f"there or give {option} on another disk")


def os_problem(err, path, option):
    """An EnvironmentProblem for an OSError on `path` (one line with the remedy)."""
    if err.errno in (errno.ENOSPC, errno.EDQUOT):
        remedy = f"free space there or give {option} on another disk"
    elif err.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        remedy = f"make it writable or give another {option}"
    else:
        remedy = f"check the path or give another {option}"
    return EnvironmentProblem(f"{option} {path}: {err.strerror or err}: {remedy}")


def check_out(out, option="--out"):
    """Refuse an --out (or --vtk, named by `option`) that cannot be a case folder, before anything
    is made: ValueError (usage), EnvironmentProblem for a disk without SPACE_MARGIN free."""
    path = os.path.abspath(out)
    if os.path.exists(path) and not os.path.isdir(path):
        raise ValueError(f"{option} {out!r} is a file, not a folder")
    parent = nearest_folder(path)
    if not os.path.isdir(parent):
        raise ValueError(f"{option} {out!r}: {parent!r} is a file, so no folder can be made under it")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {out!r}: {parent!r} is not writable")
    try:                                                # root passes os.access; a probe does not lie
        fd, probe = tempfile.mkstemp(prefix=".silo-probe-", dir=parent)
        os.close(fd)
        os.remove(probe)
    except OSError as err:
        raise ValueError(f"{option} {out!r}: cannot write in {parent!r} ({err.strerror})") from None
    check_space(out, 0, option)


def write_bytes_atomic(path, data, option="--out", publish=True):
    """Write `data` (bytes) to path + ".tmp" and rename it to path (publish=False: write `path`
    itself, a temporary name). The free space is checked first; an OSError (full disk,
    read-only) removes what was written and becomes an EnvironmentProblem naming `option`."""
    check_space(path, len(data), option)
    try:
        case_io.write_atomic(path, data, publish)
    except OSError as err:
        raise os_problem(err, path, option) from None


def write_atomic(path, text, option="--out"):
    """Text file written atomically (write_bytes_atomic)."""
    write_bytes_atomic(path, text.encode(), option)


def csv_text(header, rows, fmt):
    return ",".join(header) + "\n" + "".join(",".join(f % v for f, v in zip(fmt, r)) + "\n" for r in rows)


def write_npz(path, arrays):
    """np.load-able .npz written atomically with fixed zip dates, so that the same arrays give
    the same bytes (np.savez stamps the wall clock)."""
    write_bytes_atomic(path, npz_bytes(arrays))


def npz_bytes(arrays):
    """The bytes of write_npz's file (made in memory)."""
    import io
    import zipfile
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        for name, arr in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asarray(arr), allow_pickle=False)
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, buf.getvalue())
    return out.getvalue()
