"""Point clouds in and out: .npy, .npz, .ply, .pcd and text tables of x, y, z in metres."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._files import atomic_target as _atomic_target
from .._files import input_file, numpy_load_reason, output_path
from .._validation import check_flag, float_array
from ..exceptions import InvalidInputError
from ._scene import MAX_COORDINATE, quote

_POINT_SUFFIXES = (".npy", ".npz", ".ply", ".pcd", ".xyz", ".csv", ".txt")
_SAVE_SUFFIXES = (".npy", ".npz", ".ply")
_TEXT_SUFFIXES = (".xyz", ".csv", ".txt")

#: A text cloud (.xyz, .csv, .txt) may start with at most this many header lines.
MAX_HEADER_LINES = 100


def _point_file(path, suffixes=_POINT_SUFFIXES) -> tuple[Path, str]:
    path = output_path(path, "point-cloud")
    suffix = path.suffix.lower()
    if suffix not in suffixes:
        raise InvalidInputError(
            f"{path}: unknown point-cloud format {path.suffix!r}; use one of {', '.join(suffixes)}."
        )
    return path, suffix


def load_points(path, *, return_dropped: bool = False):
    """Read a point cloud as an (N, 3) float64 array of x, y, z in metres.

    Rows with a NaN or infinite coordinate (the pixels without a return of a real
    sensor's organised cloud) are dropped; ``return_dropped=True`` also returns
    how many.

    Parameters
    ----------
    path : str or path-like
        ``.npy`` (an (N, 3) array, or an organised (H, W, 3) one), ``.npz`` (the
        array ``"points"``, or the only array in the file), ``.ply`` (ASCII or
        binary; the ``x``, ``y``, ``z`` properties of the ``vertex`` element), ``.pcd``
        (PCL's format, ASCII, binary or binary_compressed, read by ``pypcd4``; fields
        ``x``, ``y``, ``z``) or a text table ``.xyz``, ``.csv`` or ``.txt`` (one point
        per line, the first three columns, separated by commas, semicolons or
        whitespace; header lines before the first row of three numbers and lines
        starting with ``#`` or ``//`` are skipped, but a second line of fewer than
        three numbers is data too short for a point, an error).  Other columns and
        properties, such as colour or intensity, are ignored.
    return_dropped : bool, default False
        Also return the number of rows dropped for a non-finite coordinate.

    Returns
    -------
    points : ndarray of shape (N, 3)
        An empty cloud (N = 0) is allowed: features then see no points.
    dropped : int
        Only with ``return_dropped=True``.

    Raises
    ------
    InvalidInputError
        Missing file, unknown extension, an unreadable file, an array of another
        shape, or a coordinate beyond +/-``MAX_COORDINATE`` (10 km; the units are not
        metres); the message names the file and the problem.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "cloud.csv"
    >>> _ = path.write_text("x,y,z,intensity\\n0,1,0.5,7\\nnan,nan,nan,0\\n0.2,1,0.5,9\\n")
    >>> points, dropped = load_points(path, return_dropped=True)
    >>> points.tolist(), dropped
    ([[0.0, 1.0, 0.5], [0.2, 1.0, 0.5]], 1)
    """
    return_dropped = check_flag(return_dropped, "return_dropped")
    path = input_file(path, "point-cloud", _POINT_SUFFIXES)
    suffix = path.suffix.lower()
    if suffix == ".ply":
        arr = _read_ply(path)
    elif suffix == ".pcd":
        arr = _read_pcd(path)
    elif suffix in _TEXT_SUFFIXES:
        arr = _read_text_table(path)
    else:
        arr = read_numpy_points(path, "points", "point-cloud")
    points, dropped = _check_points(arr, path, drop_nonfinite=True)
    return (points, dropped) if return_dropped else points


def read_numpy_points(path: Path, key: str, what: str) -> np.ndarray:
    try:
        loaded = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        why = numpy_load_reason(exc, f"a {path.suffix} file")
        raise InvalidInputError(f"{path}: could not read the {what} file ({why}).") from None
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        return loaded
    with loaded:
        names = list(loaded.files)
        if key in names:
            name = key
        elif len(names) == 1:
            name = names[0]
        else:
            raise InvalidInputError(
                f"{path}: the .npz file holds {names}; store the {what} as {key!r} "
                "(or as its only array)."
            )
        try:
            return loaded[name]
        except (OSError, ValueError, EOFError) as exc:
            raise InvalidInputError(f"{path}: could not read array {name!r} ({exc}).") from None


def _read_ply(path: Path) -> np.ndarray:
    # plyfile and pypcd4 (which pulls in pydantic) load with their formats only: every
    # command imports prsr.io when it starts.
    from plyfile import PlyData, PlyListProperty

    try:
        ply = PlyData.read(str(path))
    except Exception as exc:  # plyfile raises several types for malformed files
        raise InvalidInputError(f"{path}: could not read the PLY file ({exc}).") from None
    names = [e.name for e in ply.elements]
    if "vertex" not in names:
        raise InvalidInputError(
            f"{path}: the PLY file has no 'vertex' element (elements: {names})."
        )
    vertex = ply["vertex"]
    props = [p.name for p in vertex.properties]
    missing = [c for c in ("x", "y", "z") if c not in props]
    if missing:
        raise InvalidInputError(
            f"{path}: the PLY vertex element lacks {missing} (properties: {props})."
        )
    lists = [
        p.name
        for p in vertex.properties
        if p.name in ("x", "y", "z") and isinstance(p, PlyListProperty)
    ]
    if lists:
        raise InvalidInputError(
            f"{path}: the PLY vertex properties {lists} are lists; x, y and z must be scalar "
            "properties (e.g. 'property float x'), one value per vertex."
        )
    data = vertex.data
    return np.column_stack([np.asarray(data[c], dtype=np.float64) for c in "xyz"]).reshape(-1, 3)


def _read_pcd(path: Path) -> np.ndarray:
    from pypcd4 import PointCloud

    try:
        cloud = PointCloud.from_path(path)
        fields = tuple(cloud.fields)
    except Exception as exc:  # pypcd4 raises several types (pydantic, struct, lzf) when malformed
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InvalidInputError(f"{path}: could not read the PCD file ({reason}).") from None
    missing = [c for c in "xyz" if c not in fields]
    if missing:
        raise InvalidInputError(f"{path}: the PCD file lacks fields {missing} (fields: {fields}).")
    if cloud.points == 0:
        return np.zeros((0, 3))
    return np.column_stack([np.asarray(cloud.pc_data[c], dtype=np.float64) for c in "xyz"])


def _is_number_text(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _read_text_table(path: Path) -> np.ndarray:
    """The first three columns of a text table; header lines before the data skipped."""
    skip, delimiter, short = 0, None, 0
    try:
        with open(path, encoding="utf-8-sig") as fh:
            for lineno, line in enumerate(fh):
                stripped = line.strip()
                if not stripped or stripped.startswith(("#", "//")):
                    continue
                delimiter = "," if "," in stripped else ";" if ";" in stripped else None
                fields = [f.strip() for f in stripped.split(delimiter)][:3]
                numeric = all(_is_number_text(f) for f in fields)
                if len(fields) == 3 and numeric:
                    skip = lineno
                    break
                short += numeric
                if short > 1:  # data, not a header (one count line is): too few columns
                    raise InvalidInputError(
                        f"{path}: line {lineno + 1} holds {len(fields)} number"
                        f"{'s' if len(fields) > 1 else ''} ({quote(stripped)}); every point "
                        "needs x, y, z as its first three columns."
                    )
                if lineno >= MAX_HEADER_LINES:
                    raise InvalidInputError(
                        f"{path}: no row of three numbers (x, y, z) in the first "
                        f"{MAX_HEADER_LINES} lines; line {lineno + 1} reads {quote(stripped)}."
                    )
            else:
                return np.zeros((0, 3))  # header only: an empty cloud
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"{path}: could not read the point-cloud file ({exc}).") from None
    try:
        return np.loadtxt(
            path,
            delimiter=delimiter,
            skiprows=skip,
            usecols=(0, 1, 2),
            comments=("#", "//"),
            ndmin=2,
            encoding="utf-8-sig",
        )
    except (ValueError, IndexError) as exc:
        reason = str(exc).splitlines()[0]
        raise InvalidInputError(
            f"{path}: could not read the point-cloud table ({reason}); every row after the "
            "header needs x, y, z as its first three columns."
        ) from None


def _check_points(arr, path: Path, *, drop_nonfinite: bool) -> tuple[np.ndarray, int]:
    """The cloud as an (N, 3) float64 array, and how many non-finite rows were dropped."""
    arr = np.asarray(arr)
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise InvalidInputError(
            f"{path}: point coordinates must be real numbers; got an array of dtype {arr.dtype}."
        )
    if arr.ndim == 3 and arr.shape[2] == 3:
        arr = arr.reshape(-1, 3)  # an organised (H, W, 3) cloud: one point per pixel
    if arr.ndim != 2 or arr.shape[1] != 3:
        if arr.size == 0:
            return np.zeros((0, 3)), 0
        raise InvalidInputError(
            f"{path}: a point cloud must have shape (N, 3) (x, y, z per row) or (H, W, 3) (an "
            f"organised cloud); got shape {arr.shape}."
            + (" Keep the first three columns." if arr.ndim == 2 and arr.shape[1] > 3 else "")
        )
    arr = arr.astype(np.float64)
    huge = np.isfinite(arr) & (np.abs(arr) > MAX_COORDINATE)
    if huge.any():
        k, c = (int(v) for v in np.argwhere(huge)[0])
        far = int(huge.any(axis=1).sum())
        raise InvalidInputError(
            f"{path}: point {k} is out of range: coordinates must lie within "
            f"+/-{MAX_COORDINATE:g} m; got {'xyz'[c]} = {arr[k, c]:.6g} ({far} of {len(arr)} "
            "points). Are the units metres?"
        )
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        if not drop_nonfinite:
            k = int(np.flatnonzero(bad)[0])
            raise InvalidInputError(
                f"{path}: point {k} is not finite ({arr[k].tolist()}); {int(bad.sum())} of "
                f"{len(arr)} points are NaN or infinite. Drop them first."
            )
        arr = arr[~bad]
    return arr, int(bad.sum())


def save_points(path, points, *, binary: bool = True) -> Path:
    """Write an (N, 3) point cloud as ``.npy``, ``.npz`` (key ``"points"``) or ``.ply``.

    Parameters
    ----------
    path : str or path-like
    points : array_like of shape (N, 3)
    binary : bool, default True
        PLY only: binary little-endian if True, ASCII otherwise.

    Returns
    -------
    Path
    """
    binary = check_flag(binary, "binary")
    path, suffix = _point_file(path, _SAVE_SUFFIXES)
    arr = float_array(points, "points must be an (N, 3) array of x, y, z in metres")
    pts, _ = _check_points(arr, Path("points"), drop_nonfinite=False)
    with _atomic_target(path, suffix=suffix) as tmp:
        if suffix == ".npy":
            np.save(tmp, pts)
        elif suffix == ".npz":
            np.savez(tmp, points=pts)
        else:
            from plyfile import PlyData, PlyElement

            vertex = np.empty(len(pts), dtype=[("x", "f8"), ("y", "f8"), ("z", "f8")])
            vertex["x"], vertex["y"], vertex["z"] = pts.T
            PlyData([PlyElement.describe(vertex, "vertex")], text=not binary).write(tmp)
    return path
