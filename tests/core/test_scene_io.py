"""Scene folder and npz round trips, and one bad variant per FORMATS.md rule."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest

from core.errors import SceneFormatError
from core.scene import Scene
from core.scene_io import (
    load_npz,
    load_scene,
    resolve_scene,
    save_npz,
    save_scene,
    scene_content_hash,
    scene_identity,
)
from tests.utils import box_scene


def assert_scenes_equal(a: Scene, b: Scene, depth_atol: float = 0.0) -> None:
    assert a.name == b.name
    np.testing.assert_array_equal(a.rgb, b.rgb)
    np.testing.assert_allclose(a.depth, b.depth, atol=depth_atol, equal_nan=True)
    np.testing.assert_array_equal(np.isnan(a.depth), np.isnan(b.depth))
    np.testing.assert_allclose(a.K, b.K)
    np.testing.assert_allclose(a.T_world_cam, b.T_world_cam)
    np.testing.assert_allclose(a.T_world_robot, b.T_world_robot)
    assert a.table_z == b.table_z
    np.testing.assert_array_equal(a.segmentation, b.segmentation)
    assert len(a.objects) == len(b.objects)
    for oa, ob in zip(a.objects, b.objects):
        assert (oa.id, oa.urdf, oa.scale) == (ob.id, ob.urdf, ob.scale)
        np.testing.assert_allclose(oa.T_world_obj, ob.T_world_obj)


def test_folder_round_trip(tmp_path: Path, scene: Scene) -> None:
    # Depths of the synthetic scene are whole millimetres only by chance; PNG stores mm.
    loaded = load_scene(save_scene(scene, tmp_path / "s"))
    assert_scenes_equal(scene, loaded, depth_atol=0.5e-3 + 1e-7)
    again = load_scene(save_scene(loaded, tmp_path / "s2"))
    assert_scenes_equal(loaded, again)  # a second round trip is exact


def test_npz_round_trip_is_lossless(tmp_path: Path, scene: Scene) -> None:
    depth = scene.depth.copy()
    depth[5:9, 5:20] = np.nan
    holed = scene.with_depth(depth + np.float32(1e-5))
    loaded = load_npz(save_npz(holed, tmp_path / "s.npz"))
    assert_scenes_equal(holed, loaded)


def test_points_world_match_the_geometry(scene: Scene) -> None:
    points = scene.points_world()
    assert points.shape == (scene.valid.sum(), 3)
    on_box = scene.segmentation.reshape(-1).astype(bool)
    np.testing.assert_allclose(points[on_box, 2], 0.05, atol=1e-5)
    np.testing.assert_allclose(points[~on_box, 2], 0.0, atol=1e-5)


def test_pixels_to_world_inverts_projection(scene: Scene) -> None:
    from core.scene import world_to_pixels

    uv = np.array([[10.0, 7.0], [80.0, 60.0], [150.5, 100.25]])
    z = np.array([0.4, 0.55, 0.7])
    back, depth = world_to_pixels(scene.pixels_to_world(uv, z), scene.K, scene.T_world_cam)
    np.testing.assert_allclose(back, uv, atol=1e-9)
    np.testing.assert_allclose(depth, z, atol=1e-12)


def test_invalid_depth_becomes_nan(tmp_path: Path, scene: Scene) -> None:
    depth = scene.depth.copy()
    depth[0, :10] = 0.0
    folder = save_scene(scene.with_depth(depth), tmp_path / "s")
    loaded = load_scene(folder)
    assert np.isnan(loaded.depth[0, :10]).all()
    assert np.isfinite(loaded.depth[1]).all()


def test_resolve_scene_rejects_unknown_name() -> None:
    with pytest.raises(SceneFormatError, match="no_such_scene"):
        resolve_scene("no_such_scene")


def test_content_hash_changes_with_content(tmp_path: Path, scene: Scene) -> None:
    a = scene_content_hash(save_scene(scene, tmp_path / "a"))
    b = scene_content_hash(save_scene(scene, tmp_path / "b"))
    assert a == b
    rgb = scene.rgb.copy()
    rgb[0, 0] = (1, 2, 3)
    c = scene_content_hash(
        save_scene(
            Scene(name=scene.name, rgb=rgb, depth=scene.depth, K=scene.K, T_world_cam=scene.T_world_cam),
            tmp_path / "c",
        )
    )
    assert c != a


def test_an_npz_and_its_folder_twin_have_one_identity(tmp_path: Path, scene: Scene) -> None:
    folder = save_scene(scene, tmp_path / "twin")
    from_folder = load_scene(folder)  # depth quantised to millimetres, as on disk
    npz = save_npz(from_folder, tmp_path / "twin.npz")
    by_folder, by_npz = scene_identity(folder), scene_identity(npz)
    assert by_folder.name == by_npz.name == scene.name
    assert by_folder.content_hash == by_npz.content_hash
    assert (by_folder.path, by_npz.path) == (folder, npz)
    assert scene_identity(from_folder).content_hash == by_folder.content_hash and scene_identity(from_folder).path is None
    # the folder twin of an .npz holds the same data again
    again = save_scene(load_npz(npz), tmp_path / "again")
    assert scene_content_hash(again) == by_folder.content_hash


def test_identity_hash_follows_content_not_container(tmp_path: Path, scene: Scene) -> None:
    base = scene_identity(load_scene(save_scene(scene, tmp_path / "a")))
    depth = load_scene(tmp_path / "a").depth.copy()
    depth[5, 5] += 0.001
    moved = load_scene(tmp_path / "a").with_depth(depth)
    assert scene_identity(moved).content_hash != base.content_hash
    renamed = Scene(name="other", rgb=moved.rgb, depth=load_scene(tmp_path / "a").depth, K=moved.K,
                    T_world_cam=moved.T_world_cam, table_z=moved.table_z, T_world_robot=moved.T_world_robot,
                    segmentation=moved.segmentation, objects=moved.objects, depth_scale=moved.depth_scale)
    other = scene_identity(renamed)
    assert other.name == "other" and other.content_hash != base.content_hash
    # an unquantised .npz differs from its (quantised) folder twin: the data differ
    exact = scene.with_depth(scene.depth + np.float32(0.0003))
    assert scene_content_hash(save_npz(exact, tmp_path / "x.npz")) != scene_content_hash(save_scene(exact, tmp_path / "x"))


def test_identity_of_a_catalogue_name_is_the_shipped_folder() -> None:
    identity = scene_identity("single_000")
    assert identity.name == "single_000"
    assert identity.path == resolve_scene("single_000")
    assert identity.content_hash == scene_content_hash(resolve_scene("single_000"))
    assert len(identity.content_hash) == 64


# --------------------------------------------------------------------------- bad variants


def _edit_json(edit: Callable[[dict], None]) -> Callable[[Path], None]:
    def apply(folder: Path) -> None:
        path = folder / "scene.json"
        data = json.loads(path.read_text())
        edit(data)
        path.write_text(json.dumps(data))

    return apply


def _write_png(name: str, image: np.ndarray) -> Callable[[Path], None]:
    def apply(folder: Path) -> None:
        cv2.imwrite(str(folder / name), image)

    return apply


def _rotation_scaled(data: dict) -> None:
    data["T_world_cam"][0][0] *= 1.01


def _reflection(data: dict) -> None:
    for row in data["T_world_cam"][:3]:
        row[0] = -row[0]


def _last_row(data: dict) -> None:
    data["T_world_cam"][3] = [0, 0, 1, 1]


def _nan_K(data: dict) -> None:
    data["K"][0][0] = float("nan")


def _object(**changes: object) -> Callable[[dict], None]:
    def edit(data: dict) -> None:
        data["objects"][0].update(changes)

    return edit


BAD_VARIANTS: list[tuple[str, Callable[[Path], None], str, str]] = [
    ("format", _edit_json(lambda d: d.update(format="other/2")), "scene.json", "format"),
    ("name", _edit_json(lambda d: d.update(name=3)), "scene.json", "name"),
    ("K shape", _edit_json(lambda d: d.update(K=[[1, 0], [0, 1]])), "scene.json", "K"),
    ("K nan", _edit_json(_nan_K), "scene.json", "K"),
    ("K missing", _edit_json(lambda d: d.pop("K")), "scene.json", "K"),
    ("K principal point", _edit_json(lambda d: d["K"][0].__setitem__(2, 5000.0)), "scene.json", "K"),
    ("T not orthonormal", _edit_json(_rotation_scaled), "scene.json", "T_world_cam"),
    ("T reflection", _edit_json(_reflection), "scene.json", "T_world_cam"),
    ("T last row", _edit_json(_last_row), "scene.json", "T_world_cam"),
    ("T_world_robot", _edit_json(lambda d: d.update(T_world_robot=[[1, 2], [3, 4]])), "scene.json", "T_world_robot"),
    ("depth_scale 0", _edit_json(lambda d: d.update(depth_scale=0)), "scene.json", "depth_scale"),
    ("depth_scale text", _edit_json(lambda d: d.update(depth_scale="mm")), "scene.json", "depth_scale"),
    ("table_z", _edit_json(lambda d: d.update(table_z=None)), "scene.json", "table_z"),
    ("absolute urdf", _edit_json(_object(urdf="/etc/passwd")), "scene.json", "objects[0].urdf"),
    ("escaping urdf", _edit_json(_object(urdf="../../x.urdf")), "scene.json", "objects[0].urdf"),
    ("escaping pybullet_data", _edit_json(_object(urdf="pybullet_data:../../x.urdf")), "scene.json", "objects[0].urdf"),
    ("object scale", _edit_json(_object(scale=-1)), "scene.json", "objects[0].scale"),
    ("object id", _edit_json(_object(id=0)), "scene.json", "objects[0].id"),
    ("object pose", _edit_json(_object(T_world_obj=[[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])), "scene.json", "objects[0].T_world_obj"),
    ("json syntax", lambda f: (f / "scene.json").write_text("{nope"), "scene.json", "file"),
    ("json missing", lambda f: (f / "scene.json").unlink(), "scene.json", "file"),
    ("depth 8-bit RGB", _write_png("depth.png", np.zeros((120, 160, 3), np.uint8)), "depth.png", "expected 16-bit single-channel PNG, got 8-bit RGB"),
    ("depth missing", lambda f: (f / "depth.png").unlink(), "depth.png", "missing"),
    ("depth not png", lambda f: (f / "depth.png").write_bytes(b"not a png at all, really not"), "depth.png", "PNG"),
    ("depth size", _write_png("depth.png", np.zeros((60, 80), np.uint16)), "color.png", "size"),
    ("color 16-bit", _write_png("color.png", np.zeros((120, 160, 3), np.uint16)), "color.png", "expected 8-bit RGB"),
    ("color gray", _write_png("color.png", np.zeros((120, 160), np.uint8)), "color.png", "expected 8-bit RGB"),
    ("color missing", lambda f: (f / "color.png").unlink(), "color.png", "missing"),
    ("segmentation 8-bit", _write_png("segmentation.png", np.zeros((120, 160), np.uint8)), "segmentation.png", "16-bit"),
    ("segmentation size", _write_png("segmentation.png", np.zeros((12, 16), np.uint16)), "segmentation.png", "size"),
    ("segmentation ids", _write_png("segmentation.png", np.full((120, 160), 7, np.uint16)), "segmentation.png", "ids"),
]


@pytest.mark.parametrize(("label", "corrupt", "file", "field"), BAD_VARIANTS, ids=[v[0] for v in BAD_VARIANTS])
def test_bad_variant_names_file_and_field(
    scene_dir: Path, label: str, corrupt: Callable[[Path], None], file: str, field: str
) -> None:
    corrupt(scene_dir)
    with pytest.raises(SceneFormatError) as info:
        load_scene(scene_dir)
    message = str(info.value)
    assert message.startswith(file), message
    assert field in message, message
    assert "\n" not in message


def test_symlink_escaping_scene_folder_is_refused(tmp_path: Path, scene_dir: Path) -> None:
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "evil.urdf").write_text("<robot/>")
    (scene_dir / "link").symlink_to(outside)
    _edit_json(_object(urdf="link/evil.urdf"))(scene_dir)
    with pytest.raises(SceneFormatError, match=r"objects\[0\]\.urdf.*leaves"):
        load_scene(scene_dir)


def test_relative_urdf_inside_folder_is_accepted(scene_dir: Path) -> None:
    (scene_dir / "meshes").mkdir()
    (scene_dir / "meshes" / "obj.urdf").write_text("<robot/>")
    _edit_json(_object(urdf="meshes/obj.urdf"))(scene_dir)
    assert load_scene(scene_dir).objects[0].urdf == "meshes/obj.urdf"


def test_oversized_image_refused_before_decoding(scene_dir: Path) -> None:
    # A PNG header claiming 5000x5000: refused from the header alone.
    header = bytearray((scene_dir / "depth.png").read_bytes()[:33])
    header[16:20] = (5000).to_bytes(4, "big")
    header[20:24] = (5000).to_bytes(4, "big")
    (scene_dir / "depth.png").write_bytes(bytes(header) + b"\x00" * 16)
    with pytest.raises(SceneFormatError, match=r"depth\.png: size: expected at most 4096x4096"):
        load_scene(scene_dir)


def test_oversized_file_refused(scene_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import core.scene_io

    monkeypatch.setattr(core.scene_io, "MAX_FILE_BYTES", 1000)
    with pytest.raises(SceneFormatError, match="file size"):
        load_scene(scene_dir)


def test_scene_record_rejects_wrong_shapes() -> None:
    good = box_scene()
    with pytest.raises(SceneFormatError, match="rgb"):
        Scene(name="x", rgb=good.rgb[:, :, :2], depth=good.depth, K=good.K, T_world_cam=good.T_world_cam)
    with pytest.raises(SceneFormatError, match="depth"):
        Scene(name="x", rgb=good.rgb, depth=good.depth[None], K=good.K, T_world_cam=good.T_world_cam)
    with pytest.raises(SceneFormatError, match="segmentation"):
        Scene(
            name="x", rgb=good.rgb, depth=good.depth, K=good.K, T_world_cam=good.T_world_cam,
            segmentation=np.zeros((3, 3)),
        )
