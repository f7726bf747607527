import json
import math

import numpy as np
import pytest
from plyfile import PlyData, PlyElement

from prsr import io
from prsr.decision import Decision
from prsr.exceptions import InvalidInputError, SceneError
from prsr.inference.posterior import Posterior
from prsr.scene.geometry import Box, yaw_quaternion


def _doc(**box_overrides):
    box = {"id": "A", "size": [0.6, 0.4, 0.4], "position": [0.0, 1.0, 0.2]}
    box.update(box_overrides)
    return {"schema": "prsr.scene/1", "boxes": [box]}


def _write(tmp_path, data, name="scene.json"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


@pytest.fixture
def scene():
    return io.Scene(
        ids=("A", "B", "7"),
        boxes=(
            Box((0.6, 0.4, 0.4), (0.0, 1.0, 0.2)),
            Box((0.6, 0.4, 0.4), (0.0, 1.0, 0.6), yaw_quaternion(0.3), mass=2.5),
            Box((0.4, 0.3, 0.3), (0.8, 1.2, 0.15)),
        ),
        frame={"width": 2.35, "length": 5.9, "height": 2.39},
        metadata={"sensor": "kinect"},
    )


# --------------------------------------------------------------------------- scenes


def test_scene_round_trip(tmp_path, scene):
    path = io.save_scene(tmp_path / "s.json", scene)
    back = io.load_scene(path)
    assert back == scene
    assert json.loads(path.read_text())["schema"] == "prsr.scene/1"


def test_save_scene_accepts_ids_and_boxes(tmp_path, scene):
    path = io.save_scene(tmp_path / "s.json", ([1, 2, 3], scene.boxes))
    assert io.load_scene(path).ids == ("1", "2", "3")


def test_defaults_int_ids_and_renormalised_quaternion(tmp_path):
    q = [0.0, 0.0, math.sin(0.2), math.cos(0.2)]
    doc = {
        "schema": "prsr.scene/1",
        "boxes": [
            {"id": 3, "size": [1, 1, 1], "position": [0, 0, 0.5]},
            # Four digits, as a perception stack might print: norm off by ~1e-4.
            {
                "id": "x",
                "size": [1, 1, 1],
                "position": [2, 0, 0.5],
                "orientation": [round(v, 4) for v in q],
            },
        ],
    }
    s = io.load_scene(_write(tmp_path, doc))
    assert s.ids == ("3", "x")
    assert s.boxes[0].orientation == (0.0, 0.0, 0.0, 1.0)
    assert s.boxes[0].mass == 1.0
    assert np.linalg.norm(s.boxes[1].orientation) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(s.boxes[1].orientation, q, atol=1e-4)
    assert s.frame is None and s.metadata == {}


def test_error_names_field_path_and_value(tmp_path):
    doc = {
        "schema": "prsr.scene/1",
        "boxes": [{"id": k, "size": [1, 1, 1], "position": [2.0 * k, 0, 0.5]} for k in range(3)],
    }
    doc["boxes"][2]["orientation"] = [0, 0, 0, 2]
    path = _write(tmp_path, doc)
    with pytest.raises(SceneError) as err:
        io.load_scene(path)
    assert str(err.value) == (
        f"{path}: boxes[2].orientation: must be a unit quaternion (x, y, z, w); "
        "got [0, 0, 0, 2] with norm 2"
    )


@pytest.mark.parametrize(
    ("mutate", "field", "fragment"),
    [
        (lambda d: d.update(colour="red"), "colour", "unknown field"),
        (lambda d: d["boxes"][0].update(colour="red"), "boxes[0].colour", "unknown field"),
        (lambda d: d.update(schema="prsr.scene/2"), "schema", '"prsr.scene/2"'),
        (lambda d: d.pop("schema"), "(top level)", "'schema'"),
        (lambda d: d.pop("boxes"), "(top level)", "'boxes'"),
        (lambda d: d.update(boxes=[]), "boxes", "non-empty list"),
        (lambda d: d.update(boxes={"A": {}}), "boxes", "non-empty list"),
        (lambda d: d["boxes"].append(5), "boxes[1]", "JSON object; got 5"),
        (lambda d: d["boxes"][0].pop("id"), "boxes[0]", "'id'"),
        (lambda d: d["boxes"][0].pop("size"), "boxes[0]", "'size'"),
        (lambda d: d["boxes"][0].update(id=True), "boxes[0].id", "got true"),
        (lambda d: d["boxes"][0].update(id=""), "boxes[0].id", 'got ""'),
        (lambda d: d["boxes"][0].update(id=[1]), "boxes[0].id", "got [1]"),
        (lambda d: d["boxes"][0].update(size=[1, 1]), "boxes[0].size", "3 numbers; got [1, 1]"),
        (lambda d: d["boxes"][0].update(size=[1, -1, 1]), "boxes[0].size", "positive"),
        (lambda d: d["boxes"][0].update(size=[1, "a", 1]), "boxes[0].size", '"a"'),
        (lambda d: d["boxes"][0].update(position="here"), "boxes[0].position", '"here"'),
        (lambda d: d["boxes"][0].update(position=[0, 0, None]), "boxes[0].position", "null"),
        (lambda d: d["boxes"][0].update(orientation=[0, 0, 1]), "boxes[0].orientation", "4"),
        (
            lambda d: d["boxes"][0].update(orientation=[0, 0, 0, 0]),
            "boxes[0].orientation",
            "unit quaternion",
        ),
        (lambda d: d["boxes"][0].update(mass=0), "boxes[0].mass", "positive number; got 0"),
        (lambda d: d.update(frame={"width": 2.0, "depth": 3}), "frame.depth", "unknown field"),
        (lambda d: d.update(frame={"width": -2.0}), "frame.width", "got -2.0"),
        (lambda d: d.update(frame=[2, 3, 4]), "frame", "JSON object"),
        (lambda d: d.update(metadata="x"), "metadata", "JSON object"),
    ],
)
def test_malformed_scene_names_field(tmp_path, mutate, field, fragment):
    doc = _doc()
    mutate(doc)
    path = _write(tmp_path, doc)
    with pytest.raises(SceneError) as err:
        io.load_scene(path)
    message = str(err.value)
    assert message.startswith(f"{path}: {field}: "), message
    assert fragment in message


def test_unknown_field_suggests_the_close_one(tmp_path):
    doc = _doc()
    doc["boxes"][0]["positon"] = doc["boxes"][0].pop("position")
    with pytest.raises(
        SceneError,
        match=r"boxes\[0\]\.positon: unknown field \(did you mean "
        r"'position'\?\)",
    ):
        io.load_scene(_write(tmp_path, doc))


def test_duplicate_ids_name_both_boxes(tmp_path):
    doc = _doc()
    doc["boxes"].append({"id": "A", "size": [1, 1, 1], "position": [3, 0, 0.5]})
    with pytest.raises(SceneError, match=r"boxes\[1\]\.id: duplicate id \"A\" \(also boxes\[0\]"):
        io.load_scene(_write(tmp_path, doc))


def test_int_and_str_id_collide(tmp_path):
    doc = _doc(id=1)
    doc["boxes"].append({"id": "1", "size": [1, 1, 1], "position": [3, 0, 0.5]})
    with pytest.raises(SceneError, match="duplicate id"):
        io.load_scene(_write(tmp_path, doc))


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ('{"schema": "prsr.scene/1", "boxes": [}', "line 1 column 38"),
        ('{"schema": "prsr.scene/1",\n "boxes": []', "line 2"),
        ("", "not valid JSON"),
        ('{"schema": "prsr.scene/1", "boxes": [{"id": "A", "size": [NaN, 1, 1]}]}', "NaN"),
        ('{"schema": "prsr.scene/1", "schema": "x", "boxes": []}', "duplicate key 'schema'"),
    ],
)
def test_invalid_json(tmp_path, text, fragment):
    path = _write(tmp_path, text)
    with pytest.raises(InvalidInputError) as err:
        io.load_scene(path)
    assert str(err.value).startswith(f"{path}: not valid JSON")
    assert fragment in str(err.value)


def test_top_level_not_object(tmp_path):
    with pytest.raises(SceneError, match=r"\(top level\): must be a JSON object; got \[1, 2\]"):
        io.load_scene(_write(tmp_path, "[1, 2]"))


def test_missing_scene_file(tmp_path):
    with pytest.raises(InvalidInputError, match="scene file not found"):
        io.load_scene(tmp_path / "nope.json")
    with pytest.raises(InvalidInputError, match="got a folder"):
        io.load_scene(tmp_path)


def test_scene_dataclass_validates():
    b = Box((1, 1, 1), (0, 0, 0.5))
    with pytest.raises(InvalidInputError, match="one id per box"):
        io.Scene(ids=("A", "B"), boxes=(b,))
    with pytest.raises(InvalidInputError, match="unique"):
        io.Scene(ids=("A", "A"), boxes=(b, b))
    with pytest.raises(InvalidInputError, match="no box with id 'Z'"):
        io.Scene(ids=("A",), boxes=(b,)).index("Z")


@pytest.mark.parametrize(
    ("schema_path", "keys"),
    [
        ((), io._scene._SCENE_KEYS),
        (("properties", "frame"), io._scene._FRAME_KEYS),
        (("$defs", "box"), io._scene._BOX_KEYS),
    ],
)
def test_json_schema_matches_reader(schema_path, keys):
    # The published JSON Schema and the reader must accept the same fields.
    node = io.json_schema("scene")
    for key in schema_path:
        node = node[key]
    assert set(node["properties"]) == keys
    assert node["additionalProperties"] is False


def test_json_schema_required_fields():
    schema = io.json_schema("scene")
    assert set(schema["required"]) == {"schema", "boxes"}
    assert tuple(schema["$defs"]["box"]["required"]) == io._scene._BOX_REQUIRED
    assert schema["properties"]["schema"]["const"] == io.SCENE_SCHEMA


# --------------------------------------------------------------------------- point clouds


@pytest.fixture
def cloud(rng):
    return rng.normal(size=(50, 3))


def _write_ply_ascii_by_hand(path, pts, extra=True):
    # Written as text, independently of plyfile, with an extra colour property.
    lines = [
        "ply",
        "format ascii 1.0",
        f"element vertex {len(pts)}",
        "property float x",
        "property float y",
        "property float z",
    ]
    if extra:
        lines.append("property uchar red")
    lines += ["element face 0", "property list uchar int vertex_indices", "end_header"]
    lines += [" ".join(f"{v:.9g}" for v in p) + (" 200" if extra else "") for p in pts]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_load_npy_npz(tmp_path, cloud):
    np.save(tmp_path / "a.npy", cloud)
    np.savez(tmp_path / "b.npz", points=cloud, colours=np.zeros((50, 3)))
    np.savez(tmp_path / "c.npz", whatever=cloud.astype(np.float32))
    np.testing.assert_array_equal(io.load_points(tmp_path / "a.npy"), cloud)
    np.testing.assert_array_equal(io.load_points(tmp_path / "b.npz"), cloud)
    got = io.load_points(tmp_path / "c.npz")
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, cloud.astype(np.float32))


def test_load_ply_ascii(tmp_path, cloud):
    path = _write_ply_ascii_by_hand(tmp_path / "a.ply", cloud)
    got = io.load_points(path)
    assert got.shape == (50, 3) and got.dtype == np.float64
    np.testing.assert_allclose(got, cloud, rtol=1e-6, atol=1e-6)


def test_load_ply_binary(tmp_path, cloud):
    vertex = np.empty(len(cloud), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("i", "u1")])
    vertex["x"], vertex["y"], vertex["z"] = cloud.T
    vertex["i"] = 7
    for order in ("<", ">"):
        path = tmp_path / f"b{order == '<'}.ply"
        PlyData([PlyElement.describe(vertex, "vertex")], text=False, byte_order=order).write(
            str(path)
        )
        assert b"binary_" in path.read_bytes()[:80]
        np.testing.assert_array_equal(io.load_points(path), cloud.astype(np.float32))


@pytest.mark.parametrize("suffix", [".npy", ".npz", ".ply"])
@pytest.mark.parametrize("binary", [True, False])
def test_save_points_round_trip(tmp_path, cloud, suffix, binary):
    path = io.save_points(tmp_path / f"p{suffix}", cloud, binary=binary)
    np.testing.assert_array_equal(io.load_points(path), cloud)
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]


@pytest.mark.parametrize("suffix", [".npy", ".ply"])
def test_empty_cloud_allowed(tmp_path, suffix):
    path = tmp_path / f"e{suffix}"
    if suffix == ".ply":
        _write_ply_ascii_by_hand(path, np.zeros((0, 3)))
    else:
        np.save(path, np.zeros((0, 3)))
    got = io.load_points(path)
    assert got.shape == (0, 3)


@pytest.mark.parametrize(
    ("array", "fragment"),
    [
        (np.zeros((10, 4)), "organised cloud); got shape (10, 4). Keep the first three columns"),
        (np.zeros(9), "got shape (9,)"),
        (np.zeros((3, 3, 4)), "or (H, W, 3) (an organised cloud); got shape (3, 3, 4)"),
        (np.array([["a", "b", "c"]]), "dtype <U1"),
    ],
)
def test_bad_cloud(tmp_path, array, fragment):
    path = tmp_path / "bad.npy"
    np.save(path, array)
    with pytest.raises(InvalidInputError) as err:
        io.load_points(path)
    assert str(err.value).startswith(str(path))
    assert fragment in str(err.value)


def test_cloud_out_of_range_is_refused(tmp_path, cloud):
    far = cloud.copy()
    far[3, 2] = 2.5e7  # a coordinate in micrometres, or garbage
    np.save(tmp_path / "far.npy", far)
    np.savetxt(tmp_path / "far.csv", far, delimiter=",")
    for name in ("far.npy", "far.csv"):
        with pytest.raises(InvalidInputError) as err:
            io.load_points(tmp_path / name)
        message = str(err.value)
        assert message.startswith(f"{tmp_path / name}: point 3 is out of range"), message
        assert "z = 2.5e+07 (1 of" in message and "Are the units metres?" in message


@pytest.mark.parametrize("suffix", [".npy", ".npz"])
def test_a_text_file_named_like_numpy_is_not_called_a_pickle(tmp_path, suffix):
    path = tmp_path / f"cloud{suffix}"
    path.write_text("0 1 0.5\n")
    with pytest.raises(InvalidInputError) as err:
        io.load_points(path)
    assert (
        str(err.value)
        == f"{path}: could not read the point-cloud file (it is not a {suffix} file)."
    )


def test_two_column_cloud_gets_no_hint_to_keep_three(tmp_path):
    np.save(tmp_path / "xy.npy", np.zeros((10, 2)))
    with pytest.raises(InvalidInputError, match=r"got shape \(10, 2\)\.$"):
        io.load_points(tmp_path / "xy.npy")


def test_a_folder_or_no_path_is_named_as_such_for_clouds_and_matrices(tmp_path):
    """A folder has no extension: it used to be called an unknown format ''."""
    with pytest.raises(InvalidInputError, match="expected a point-cloud file; got a folder"):
        io.load_points(tmp_path)
    with pytest.raises(InvalidInputError, match="expected a probability-matrix file; got a fold"):
        io.load_probabilities(tmp_path)
    with pytest.raises(InvalidInputError, match="must be a point-cloud file's path; got None"):
        io.load_points(None)
    with pytest.raises(InvalidInputError, match="must be a probability-matrix file's path; got 3"):
        io.load_probabilities(3)


def test_bad_cloud_files(tmp_path, cloud):
    with pytest.raises(InvalidInputError, match="point-cloud file not found"):
        io.load_points(tmp_path / "missing.ply")
    with pytest.raises(InvalidInputError, match=r"unknown point-cloud format '\.las'; use one of"):
        io.load_points(tmp_path / "cloud.las")
    np.savez(tmp_path / "two.npz", a=cloud, b=cloud)
    with pytest.raises(InvalidInputError, match=r"holds \['a', 'b'\]; store the point-cloud"):
        io.load_points(tmp_path / "two.npz")
    np.save(tmp_path / "obj.npy", np.array([{"x": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(InvalidInputError, match="could not read"):
        io.load_points(tmp_path / "obj.npy")
    (tmp_path / "junk.ply").write_bytes(b"not a ply file\n")
    with pytest.raises(InvalidInputError, match="could not read the PLY file"):
        io.load_points(tmp_path / "junk.ply")
    (tmp_path / "junk.npy").write_bytes(b"\x93NUMPY garbage")
    with pytest.raises(InvalidInputError, match="could not read"):
        io.load_points(tmp_path / "junk.npy")


def test_ply_without_xyz(tmp_path):
    v = np.zeros(3, dtype=[("u", "f4"), ("v", "f4")])
    PlyData([PlyElement.describe(v, "vertex")]).write(str(tmp_path / "uv.ply"))
    with pytest.raises(InvalidInputError, match=r"lacks \['x', 'y', 'z'\]"):
        io.load_points(tmp_path / "uv.ply")
    PlyData([PlyElement.describe(v, "point")]).write(str(tmp_path / "pt.ply"))
    with pytest.raises(InvalidInputError, match="no 'vertex' element"):
        io.load_points(tmp_path / "pt.ply")


@pytest.mark.parametrize("encoding", ["ascii", "binary", "binary_compressed"])
def test_load_pcd(tmp_path, cloud, encoding):
    from pypcd4 import Encoding, PointCloud

    # Repeated rows, so that binary_compressed does compress (pypcd4 falls back to binary
    # when LZF would not shrink the data).
    xyz = np.tile(cloud[:10], (5, 1)).astype(np.float32)
    path = tmp_path / f"c_{encoding}.pcd"
    PointCloud.from_xyz_points(xyz).save(path, encoding=Encoding(encoding))
    assert f"DATA {encoding}".encode() in path.read_bytes()[:400]
    got = io.load_points(path)
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, xyz)
    # Extra fields (intensity) are ignored; NaN points of an organised cloud dropped.
    xyzi = np.column_stack([xyz, np.arange(len(xyz), dtype=np.float32)])
    xyzi[[0, 9], :3] = np.nan
    PointCloud.from_xyzi_points(xyzi).save(path, encoding=Encoding(encoding))
    points, dropped = io.load_points(path, return_dropped=True)
    assert dropped == 2
    np.testing.assert_array_equal(points, np.delete(xyz, [0, 9], axis=0))


def test_bad_pcd(tmp_path):
    from pypcd4 import PointCloud

    (tmp_path / "junk.pcd").write_bytes(b"VERSION 0.7\nFIELDS x y z\ngarbage\n")
    with pytest.raises(InvalidInputError, match=r"junk\.pcd: could not read the PCD file"):
        io.load_points(tmp_path / "junk.pcd")
    fields = ("u", "v")
    arr = np.zeros((4, 2), dtype=np.float32)
    PointCloud.from_points(arr, fields, (np.float32, np.float32)).save(tmp_path / "uv.pcd")
    with pytest.raises(InvalidInputError, match=r"lacks fields \['x', 'y', 'z'\]"):
        io.load_points(tmp_path / "uv.pcd")


def _table(points, sep, header=(), extra=False):
    rows = [sep.join(repr(float(v)) for v in p) + (f"{sep}255" if extra else "") for p in points]
    return "\n".join([*header, *rows]) + "\n"


@pytest.mark.parametrize(
    ("name", "sep", "header", "extra"),
    [
        ("c.xyz", " ", (), False),
        ("c.xyz", "  ", ("//X Y Z R",), True),  # CloudCompare's header, extra column
        ("c.csv", ",", ("x,y,z,intensity",), True),
        ("c.csv", ", ", ("# exported", "X, Y, Z"), False),
        ("c.csv", ";", ("x;y;z",), False),
        ("c.txt", "\t", ("50", "points in metres"), True),  # a count line, then a title
    ],
)
def test_load_text_tables(tmp_path, cloud, name, sep, header, extra):
    path = tmp_path / name
    path.write_text(_table(cloud, sep, header, extra))
    got = io.load_points(path)
    np.testing.assert_array_equal(got, cloud)  # repr round-trips floats exactly


def test_text_table_nan_rows_and_errors(tmp_path, cloud):
    text = _table(cloud[:3], ",", ("x,y,z",)) + "nan,nan,nan\n1,inf,0\n" + _table(cloud[3:5], ",")
    (tmp_path / "n.csv").write_text(text)
    points, dropped = io.load_points(tmp_path / "n.csv", return_dropped=True)
    assert dropped == 2
    np.testing.assert_array_equal(points, cloud[:5])
    (tmp_path / "h.csv").write_text("x,y,z\n")
    assert io.load_points(tmp_path / "h.csv").shape == (0, 3)
    (tmp_path / "short.csv").write_text("x,y,z\n1,2,3\n4,5\n")
    with pytest.raises(
        InvalidInputError, match=r"short\.csv: could not read the point-cloud table"
    ):
        io.load_points(tmp_path / "short.csv")
    (tmp_path / "word.xyz").write_text("1 2 3\n4 five 6\n")
    with pytest.raises(InvalidInputError, match="first three columns"):
        io.load_points(tmp_path / "word.xyz")
    # rows of numbers that are too short are data, not a header (they read as an
    # empty cloud before)
    (tmp_path / "xy.csv").write_text("x,y\n0.1,0.2\n0.3,0.4\n")
    with pytest.raises(InvalidInputError, match=r'xy\.csv: line 3 holds 2 numbers \("0\.3,0\.4"\)'):
        io.load_points(tmp_path / "xy.csv")
    (tmp_path / "prose.txt").write_text("not a cloud\n" * 200)
    with pytest.raises(InvalidInputError, match=r"no row of three numbers \(x, y, z\)"):
        io.load_points(tmp_path / "prose.txt")


def test_nan_rows_dropped_and_counted(tmp_path, cloud):
    noisy = cloud.copy()
    noisy[[1, 4]] = np.nan
    noisy[7, 0] = -np.inf
    keep = np.setdiff1d(np.arange(len(cloud)), [1, 4, 7])
    np.save(tmp_path / "n.npy", noisy)
    points, dropped = io.load_points(tmp_path / "n.npy", return_dropped=True)
    assert dropped == 3
    np.testing.assert_array_equal(points, cloud[keep])
    np.testing.assert_array_equal(io.load_points(tmp_path / "n.npy"), cloud[keep])
    vertex = np.empty(len(noisy), dtype=[("x", "f8"), ("y", "f8"), ("z", "f8")])
    vertex["x"], vertex["y"], vertex["z"] = noisy.T
    PlyData([PlyElement.describe(vertex, "vertex")]).write(str(tmp_path / "n.ply"))
    points, dropped = io.load_points(tmp_path / "n.ply", return_dropped=True)
    assert dropped == 3
    np.testing.assert_array_equal(points, cloud[keep])
    np.save(tmp_path / "all.npy", np.full((6, 3), np.nan))
    points, dropped = io.load_points(tmp_path / "all.npy", return_dropped=True)
    assert points.shape == (0, 3) and dropped == 6
    with pytest.raises(InvalidInputError, match="point 1 is not finite"):
        io.save_points(tmp_path / "out.npy", noisy)  # writing still refuses them


def test_organised_cloud_with_nans(tmp_path, rng):
    grid = rng.normal(size=(6, 8, 3))
    holes = rng.uniform(size=(6, 8)) < 0.3
    grid[holes] = np.nan
    np.save(tmp_path / "o.npy", grid)
    np.savez(tmp_path / "o.npz", points=grid.astype(np.float32))
    points, dropped = io.load_points(tmp_path / "o.npy", return_dropped=True)
    assert dropped == int(holes.sum()) > 0
    # Row-major pixel order, holes left out.
    expected = np.array([grid[r, c] for r in range(6) for c in range(8) if not holes[r, c]])
    np.testing.assert_array_equal(points, expected)
    points32 = io.load_points(tmp_path / "o.npz")
    np.testing.assert_array_equal(points32, expected.astype(np.float32))


# --------------------------------------------------------------------------- probabilities


def test_load_probabilities(tmp_path, rng):
    P = rng.uniform(size=(3, 3))
    np.save(tmp_path / "p.npy", P)
    np.savetxt(tmp_path / "p.csv", P, delimiter=",")
    expected = P.copy()
    np.fill_diagonal(expected, 0.0)
    np.testing.assert_array_equal(io.load_probabilities(tmp_path / "p.npy", n=3), expected)
    np.testing.assert_allclose(io.load_probabilities(tmp_path / "p.csv", n=3), expected)
    with pytest.raises(InvalidInputError, match=r"must be \(4, 4\).*got shape \(3, 3\)"):
        io.load_probabilities(tmp_path / "p.npy", n=4)
    np.save(tmp_path / "q.npy", P + 1.0)
    with pytest.raises(InvalidInputError, match=r"probabilities in \[0, 1\]"):
        io.load_probabilities(tmp_path / "q.npy")
    with pytest.raises(InvalidInputError, match="not found"):
        io.load_probabilities(tmp_path / "r.npy")
    with pytest.raises(InvalidInputError, match="unknown probability-matrix format"):
        io.load_probabilities(tmp_path / "p.txt")


def test_empty_probability_csv_is_one_clear_error(tmp_path, recwarn):
    (tmp_path / "e.csv").write_text("")
    with pytest.raises(InvalidInputError, match=r"e\.csv: the CSV file holds no numbers"):
        io.load_probabilities(tmp_path / "e.csv")
    assert not recwarn.list  # numpy's "input contained no data" does not leak out


# --------------------------------------------------------------------------- writing


def test_atomic_write_keeps_old_file_on_error(tmp_path):
    path = tmp_path / "out.json"
    path.write_text("old")
    with pytest.raises(TypeError):
        io.atomic_write_text(path, 12345)  # not text: fails inside the write
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]
    io.atomic_write_text(path, "new")
    assert path.read_text() == "new"


def test_atomic_write_of_a_name_near_the_file_system_limit(tmp_path):
    path = tmp_path / ("n" * 250)  # the temporary file's name must stay under 255 bytes
    io.atomic_write_text(path, "x")
    assert path.read_text() == "x"
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_check_writable_and_output_folder(tmp_path):
    assert io.check_writable(tmp_path / "r.json") == tmp_path / "r.json"
    assert list(tmp_path.iterdir()) == []  # the probe leaves nothing behind
    with pytest.raises(InvalidInputError, match=r"--out .*: is a folder"):
        io.check_writable(tmp_path)
    (tmp_path / "f").write_text("")
    with pytest.raises(InvalidInputError, match=r"the folder .*f is not a folder"):
        io.check_writable(tmp_path / "f" / "r.json")
    with pytest.raises(InvalidInputError, match=r"--report .*: is a file, not a folder"):
        io.check_output_folder(tmp_path / "f", "--report")
    with pytest.raises(InvalidInputError, match="cannot create the folder"):
        io.check_output_folder(tmp_path / "f" / "sub")
    made = io.check_output_folder(tmp_path / "a" / "b")
    assert made.is_dir() and list(made.iterdir()) == []


def test_atomic_write_missing_folder(tmp_path):
    with pytest.raises(InvalidInputError, match="does not exist"):
        io.atomic_write_text(tmp_path / "no" / "out.json", "x")


def test_decision_to_dict_keys_by_id_and_nulls_nan():
    M = np.array([[0.0, 0.9, 0.2], [0.1, 0.0, 0.3], [0.0, 0.05, 0.0]])
    rhat = np.array([[np.nan, 1.0, 1.002], [1.0, np.nan, np.nan], [1.0, 1.0, np.nan]])
    post = Posterior(
        marginals=M,
        method="mcmc",
        num_worlds=4000,
        diagnostics={
            "rhat": rhat,
            "ess": np.full((3, 3), 900.0),
            "chains": 4,
            "accept": np.array([0.5, 0.25, 0.75]),
            "ok": np.bool_(True),
        },
    )
    dec = Decision.from_posterior(post)
    P = M + 0.01
    out = io.decision_to_dict(dec, ["a", "b", "c"], P, probabilities_source="classifier")
    text = json.dumps(out, allow_nan=False)  # strict JSON: no NaN left
    back = json.loads(text)
    # Expected costs are the row sums of the marginals (Eq. 13): a 1.1, b 0.4, c 0.05.
    assert back["chosen"] == "c"
    assert back["expected_costs"] == pytest.approx({"a": 1.1, "b": 0.4, "c": 0.05})
    assert back["marginals"] == {
        "a": {"b": 0.9, "c": 0.2},
        "b": {"a": 0.1, "c": 0.3},
        "c": {"a": 0.0, "b": 0.05},
    }
    assert back["probabilities"]["b"]["c"] == pytest.approx(0.31)
    assert back["diagnostics"]["rhat"]["b"] == {"a": 1.0, "c": None}
    assert back["diagnostics"]["ess"]["a"]["c"] == 900.0
    assert back["diagnostics"]["chains"] == 4
    assert back["diagnostics"]["accept"] == [0.5, 0.25, 0.75]  # length n, yet per chain
    assert back["diagnostics"]["ok"] is True
    assert back["diagnostics"]["num_worlds"] == 4000
    assert back["ids"] == ["a", "b", "c"] and back["method"] == "mcmc"
    assert set(back) == set(io.json_schema("decision")["required"])
