"""Reading and writing scene folders (FORMATS.md) and the lossless native ``.npz`` form.

Every rule of FORMATS.md is checked here, where data enters, and a broken rule
raises :class:`SceneFormatError` naming the file, the field and what was expected.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from core.errors import SceneFormatError
from core.scene import (
    DEFAULT_DEPTH_SCALE,
    MAX_FILE_BYTES,
    MAX_IMAGE_SIDE,
    Scene,
    SceneObject,
)
from core.transforms import check_transform

SCENE_FORMAT = "grasplab.scene/1"
SCENE_JSON = "scene.json"
COLOR_PNG = "color.png"
DEPTH_PNG = "depth.png"
SEGMENTATION_PNG = "segmentation.png"
PYBULLET_DATA_PREFIX = "pybullet_data:"
SCENE_FILES = (SCENE_JSON, COLOR_PNG, DEPTH_PNG, SEGMENTATION_PNG)
UINT16_MAX = 65535

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_COLOR_TYPES = {0: "grayscale", 2: "RGB", 3: "palette", 4: "grayscale+alpha", 6: "RGBA"}
_PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}


def static_scenes_dir() -> Path:
    """The folder of the shipped scenes (package data)."""
    import static_scenes

    return Path(static_scenes.__file__).resolve().parent


def shipped_scene_names() -> list[str]:
    """Names of the shipped scenes, sorted."""
    root = static_scenes_dir()
    return sorted(p.parent.name for p in root.glob(f"*/{SCENE_JSON}"))


def default_scene_name() -> str:
    """The shipped scene that `serve` and `demo` open by default (from manifest.json)."""
    manifest = static_scenes_dir() / "manifest.json"
    if manifest.is_file():
        data = json.loads(manifest.read_text())
        if isinstance(data, dict) and data.get("default"):
            return str(data["default"])
    names = shipped_scene_names()
    if not names:
        raise SceneFormatError(str(static_scenes_dir()), "manifest.json", "no shipped scenes found")
    return names[0]


def resolve_scene(name_or_path: str | os.PathLike[str], scenes_dir: Path | None = None) -> Path:
    """Turn a scene folder path, or the name of a shipped scene, into a folder path.

    A plain name is looked up under ``scenes_dir`` first (when given), then among the
    shipped scenes. Raises SceneFormatError when nothing matches.
    """
    path = Path(name_or_path)
    if path.is_dir() or path.suffix == ".npz":
        return path
    text = str(name_or_path)
    if os.sep not in text and "/" not in text:
        for root in (scenes_dir, static_scenes_dir()):
            if root is not None and (root / text / SCENE_JSON).is_file():
                return root / text
    raise SceneFormatError(
        text, "scene", f"no scene folder or shipped scene of that name (shipped: {shipped_scene_names()})"
    )


def load_any(name_or_path: str | os.PathLike[str], scenes_dir: Path | None = None) -> Scene:
    """Load a scene folder, a native ``.npz`` or a shipped scene by name."""
    path = resolve_scene(name_or_path, scenes_dir)
    return load_npz(path) if path.suffix == ".npz" else load_scene(path)


# --------------------------------------------------------------------------- PNG checks


def _check_size(path: Path) -> None:
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise SceneFormatError(
            path.name, "file size", f"expected at most {MAX_FILE_BYTES} bytes, got {size}"
        )


def _png_header(path: Path) -> tuple[int, int, int, int]:
    """Read (width, height, bit depth, colour type) from a PNG's IHDR without decoding it."""
    with path.open("rb") as f:
        head = f.read(33)
    if len(head) < 33 or head[:8] != PNG_SIGNATURE or head[12:16] != b"IHDR":
        raise SceneFormatError(path.name, "file", "expected a PNG image")
    width = int.from_bytes(head[16:20], "big")
    height = int.from_bytes(head[20:24], "big")
    return width, height, head[24], head[25]


def _describe_png(bit_depth: int, color_type: int) -> str:
    return f"{bit_depth}-bit {_PNG_COLOR_TYPES.get(color_type, f'type {color_type}')}"


def _read_png(
    path: Path, field: str, bit_depth: int, channels: int, expected: str
) -> npt.NDArray[np.generic]:
    """Check a PNG's header against the expected bit depth and channels, then decode it."""
    if not path.is_file():
        raise SceneFormatError(path.name, field, "required file is missing")
    _check_size(path)
    width, height, depth_bits, color_type = _png_header(path)
    if width > MAX_IMAGE_SIDE or height > MAX_IMAGE_SIDE:
        raise SceneFormatError(
            path.name,
            "size",
            f"expected at most {MAX_IMAGE_SIDE}x{MAX_IMAGE_SIDE} pixels, got {width}x{height}",
        )
    if depth_bits != bit_depth or _PNG_CHANNELS.get(color_type) != channels or color_type == 3:
        raise SceneFormatError(
            path.name, field, f"expected {expected} PNG, got {_describe_png(depth_bits, color_type)}"
        )
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise SceneFormatError(path.name, field, "PNG could not be decoded")
    return image


# --------------------------------------------------------------------------- scene.json


def _read_json(path: Path) -> dict[str, object]:
    if not path.is_file():
        raise SceneFormatError(path.name, "file", "required file is missing")
    _check_size(path)
    data = _parse_json(path.read_bytes(), path.name, "file")
    if not isinstance(data, dict):
        raise SceneFormatError(path.name, "file", "expected a JSON object")
    return data


def _parse_json(text: bytes | str, source: str, field: str) -> object:
    """Decode JSON text; malformed or too deeply nested JSON is a SceneFormatError."""
    try:
        return json.loads(text)
    except RecursionError:
        raise SceneFormatError(source, field, "expected valid JSON (nested too deeply)") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SceneFormatError(source, field, f"expected valid JSON ({exc})") from None


def _number(data: dict[str, object], key: str, source: str, default: float | None = None) -> float:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise SceneFormatError(source, key, f"expected a finite number, got {value!r}")
    return float(value)


def _matrix(value: object, shape: tuple[int, int], source: str, field: str) -> np.ndarray:
    """A JSON matrix: exactly ``shape`` nested lists of JSON numbers (never strings or bools)."""
    n_rows, n_cols = shape
    if not isinstance(value, list) or any(not isinstance(row, list) for row in value):
        raise SceneFormatError(source, field, f"expected a {n_rows}x{n_cols} matrix (a list of rows), got {_brief(value)}")
    got = (len(value), *({len(row) for row in value} or {0}))
    if got != shape:
        raise SceneFormatError(source, field, f"expected a {n_rows}x{n_cols} matrix, got shape {_shape_text(value)}")
    for i, row in enumerate(value):
        for j, item in enumerate(row):
            if isinstance(item, bool) or not isinstance(item, int | float):
                raise SceneFormatError(source, f"{field}[{i}][{j}]", f"expected a number, got {_brief(item)}")
    array = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(array)):
        raise SceneFormatError(source, field, "expected finite values")
    return array


def _shape_text(rows: list[list[object]]) -> str:
    lengths = sorted({len(row) for row in rows})
    return f"({len(rows)}, {lengths[0]})" if len(lengths) == 1 else f"{len(rows)} rows of lengths {lengths}"


def _brief(value: object) -> str:
    """A short repr for an error line (a crafted value may be huge or deeply nested)."""
    if isinstance(value, list | dict):
        return f"a JSON {'list' if isinstance(value, list) else 'object'}"
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def check_urdf_reference(urdf: object, scene_dir: Path | None, source: str, field: str) -> str:
    """Validate an object's ``urdf`` reference (FORMATS.md); return it unchanged.

    ``pybullet_data:<path>`` resolves inside the installed ``pybullet_data`` folder
    (``pybullet_data.getDataPath()``; generated scenes use these names). Any other
    reference resolves against ``scene_dir``, the scene folder (for an ``.npz``, the
    folder holding it). The file must exist there, and neither form may leave its folder
    (after resolving ``..`` and symbolic links). With ``scene_dir`` None (a scene in
    memory) a relative path is only checked not to climb out.
    """
    if not isinstance(urdf, str) or not urdf:
        raise SceneFormatError(source, field, f"expected a non-empty string, got {_brief(urdf)}")
    if urdf.startswith(PYBULLET_DATA_PREFIX):
        inner = urdf[len(PYBULLET_DATA_PREFIX) :]
        _check_inside(inner, _pybullet_data_root(), source, field, "pybullet_data")
    else:
        _check_inside(urdf, scene_dir, source, field, "the scene folder")
    return urdf


def _pybullet_data_root() -> Path | None:
    try:
        import pybullet_data  # data-only module: does not import pybullet
    except ImportError:
        return None
    return Path(pybullet_data.getDataPath()).resolve()


def _check_inside(relative: str, root: Path | None, source: str, field: str, where: str) -> None:
    if Path(relative).is_absolute() or relative.startswith(("/", "\\")) or ":" in relative:
        raise SceneFormatError(source, field, f"expected a relative path inside {where}, got {_brief(relative)}")
    parts = Path(relative).parts
    if ".." in parts and root is None:
        raise SceneFormatError(source, field, f"path {_brief(relative)} leaves {where}")
    if root is not None:
        resolved = (root / relative).resolve()
        if not resolved.is_relative_to(root.resolve()):
            raise SceneFormatError(source, field, f"path {_brief(relative)} leaves {where}")
        if not resolved.is_file():
            raise SceneFormatError(source, field, f"file {_brief(relative)} does not exist in {where}")


def _parse_objects(value: object, scene_dir: Path | None, source: str) -> tuple[SceneObject, ...]:
    if not isinstance(value, list):
        raise SceneFormatError(source, "objects", "expected a list")
    objects = []
    seen: set[int] = set()
    for i, item in enumerate(value):
        field = f"objects[{i}]"
        if not isinstance(item, dict):
            raise SceneFormatError(source, field, "expected an object")
        obj_id = item.get("id")
        if isinstance(obj_id, bool) or not isinstance(obj_id, int) or obj_id <= 0:
            raise SceneFormatError(source, f"{field}.id", f"expected a positive integer, got {obj_id!r}")
        if obj_id in seen:
            raise SceneFormatError(source, f"{field}.id", f"duplicate id {obj_id}")
        seen.add(obj_id)
        urdf = check_urdf_reference(item.get("urdf"), scene_dir, source, f"{field}.urdf")
        scale = _number(item, "scale", source, default=1.0)
        if scale <= 0:
            raise SceneFormatError(source, f"{field}.scale", f"expected a positive number, got {scale}")
        T = check_transform(
            _matrix(item.get("T_world_obj"), (4, 4), source, f"{field}.T_world_obj"),
            source,
            f"{field}.T_world_obj",
        )
        objects.append(SceneObject(id=obj_id, urdf=urdf, scale=scale, T_world_obj=T))
    return tuple(objects)


def parse_scene_json(data: dict[str, object], scene_dir: Path | None, source: str) -> dict[str, object]:
    """Validate the fields of a ``scene.json`` object; return Scene keyword arguments."""
    fmt = data.get("format")
    if fmt != SCENE_FORMAT:
        raise SceneFormatError(source, "format", f"expected {SCENE_FORMAT!r}, got {fmt!r}")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise SceneFormatError(source, "name", f"expected a non-empty string, got {name!r}")
    K = _matrix(data.get("K"), (3, 3), source, "K")
    if K[0, 0] <= 0 or K[1, 1] <= 0 or not np.allclose(K[2], [0, 0, 1]):
        raise SceneFormatError(source, "K", "expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0")
    T_world_cam = check_transform(_matrix(data.get("T_world_cam"), (4, 4), source, "T_world_cam"), source, "T_world_cam")
    depth_scale = _number(data, "depth_scale", source, default=DEFAULT_DEPTH_SCALE)
    if depth_scale <= 0:
        raise SceneFormatError(source, "depth_scale", f"expected a positive number, got {depth_scale}")
    table_z = _number(data, "table_z", source, default=0.0)
    T_world_robot = np.eye(4)
    if "T_world_robot" in data:
        T_world_robot = check_transform(
            _matrix(data["T_world_robot"], (4, 4), source, "T_world_robot"), source, "T_world_robot"
        )
    objects = _parse_objects(data.get("objects", []), scene_dir, source)
    return {
        "name": name,
        "K": K,
        "T_world_cam": T_world_cam,
        "depth_scale": depth_scale,
        "table_z": table_z,
        "T_world_robot": T_world_robot,
        "objects": objects,
    }


# --------------------------------------------------------------------------- folders


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Load and validate a scene folder (FORMATS.md).

    Raises:
        SceneFormatError: naming the file and the field that broke a rule.
    """
    folder = Path(path)
    if not folder.is_dir():
        raise SceneFormatError(str(folder), "scene", "expected a scene folder")
    json_path = folder / SCENE_JSON
    fields = parse_scene_json(_read_json(json_path), folder.resolve(), SCENE_JSON)
    rgb_bgr = _read_png(folder / COLOR_PNG, "image", 8, 3, "8-bit RGB")
    depth_raw = _read_png(folder / DEPTH_PNG, "image", 16, 1, "16-bit single-channel")
    K = fields["K"]
    height, width = depth_raw.shape
    _check_same_size(COLOR_PNG, rgb_bgr.shape[:2], (height, width))
    _check_k_matches(K, width, height)  # type: ignore[arg-type]
    segmentation = None
    seg_path = folder / SEGMENTATION_PNG
    if seg_path.exists():
        seg_raw = _read_png(seg_path, "image", 16, 1, "16-bit single-channel")
        _check_same_size(SEGMENTATION_PNG, seg_raw.shape, (height, width))
        segmentation = seg_raw.astype(np.int32)
        known = {0} | {obj.id for obj in fields["objects"]}  # type: ignore[attr-defined]
        unknown = sorted(set(np.unique(segmentation).tolist()) - known)
        if fields["objects"] and unknown:
            raise SceneFormatError(
                SEGMENTATION_PNG, "ids", f"expected only object ids {sorted(known)}, found {unknown}"
            )
    if not np.any(depth_raw):
        raise SceneFormatError(DEPTH_PNG, "depth", "no valid depth (every pixel is 0)")
    depth = depth_raw.astype(np.float32) / np.float32(fields["depth_scale"])
    return Scene(
        rgb=cv2.cvtColor(rgb_bgr, cv2.COLOR_BGR2RGB),
        depth=depth,
        segmentation=segmentation,
        **fields,  # type: ignore[arg-type]
    )


def _check_same_size(file: str, got: tuple[int, ...], expected: tuple[int, int]) -> None:
    if tuple(got) != expected:
        raise SceneFormatError(
            file, "size", f"expected {expected[1]}x{expected[0]} like depth.png, got {got[1]}x{got[0]}"
        )


def _check_k_matches(K: np.ndarray, width: int, height: int) -> None:
    """The principal point must lie inside the image that K describes."""
    cx, cy = K[0, 2], K[1, 2]
    if not (0 <= cx <= width and 0 <= cy <= height):
        raise SceneFormatError(
            SCENE_JSON, "K", f"principal point ({cx}, {cy}) lies outside the {width}x{height} images"
        )


def scene_json_dict(scene: Scene) -> dict[str, object]:
    """The ``scene.json`` object of a scene."""
    return {
        "format": SCENE_FORMAT,
        "name": scene.name,
        "K": scene.K.tolist(),
        "T_world_cam": scene.T_world_cam.tolist(),
        "depth_scale": scene.depth_scale,
        "table_z": scene.table_z,
        "T_world_robot": scene.T_world_robot.tolist(),
        "objects": [
            {"id": o.id, "urdf": o.urdf, "scale": o.scale, "T_world_obj": np.asarray(o.T_world_obj).tolist()}
            for o in scene.objects
        ],
    }


def depth_to_png_units(depth: npt.NDArray[np.floating], depth_scale: float) -> npt.NDArray[np.uint16]:
    """Depth in metres (NaN invalid) to uint16 PNG units; 0 marks an invalid pixel."""
    scaled = np.rint(np.nan_to_num(depth, nan=0.0) * depth_scale)
    if scaled.max(initial=0) > UINT16_MAX:
        raise SceneFormatError(
            DEPTH_PNG, "depth", f"depth beyond {UINT16_MAX / depth_scale:.2f} m does not fit 16 bits"
        )
    return np.clip(scaled, 0, UINT16_MAX).astype(np.uint16)


def save_scene(scene: Scene, path: str | os.PathLike[str]) -> Path:
    """Write a scene folder (FORMATS.md). Depth is quantised to ``1/depth_scale`` m.

    Returns:
        The folder path.
    """
    folder = Path(path)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / SCENE_JSON).write_text(json.dumps(scene_json_dict(scene), indent=2) + "\n")
    png_flags = [cv2.IMWRITE_PNG_COMPRESSION, 9]
    cv2.imwrite(str(folder / COLOR_PNG), cv2.cvtColor(scene.rgb, cv2.COLOR_RGB2BGR), png_flags)
    cv2.imwrite(str(folder / DEPTH_PNG), depth_to_png_units(scene.depth, scene.depth_scale), png_flags)
    seg_path = folder / SEGMENTATION_PNG
    if scene.segmentation is not None:
        cv2.imwrite(str(seg_path), scene.segmentation.astype(np.uint16), png_flags)
    elif seg_path.exists():
        seg_path.unlink()
    return folder


CONTENT_HASH_VERSION = b"grasplab.scene-content/1"


@dataclass(frozen=True)
class SceneIdentity:
    """Who a scene is, for the label store and training: one definition for every caller.

    Attributes:
        name: the ``name`` field of scene.json (or of the .npz's scene_json): the key of
            the scene in a label store, whatever folder, file or catalogue name it was
            opened by.
        content_hash: SHA-256 (hex) over the decoded content (scene.json fields, RGB,
            depth in metres, segmentation). It does not depend on the container: an
            ``.npz`` and its folder twin holding the same data have the same hash.
        path: the folder or ``.npz`` the scene was read from, None for a scene in memory.
    """

    name: str
    content_hash: str
    path: Path | None = None


def scene_content_hash(scene: Scene | str | os.PathLike[str], scenes_dir: Path | None = None) -> str:
    """The content hash of a scene, a scene folder, an ``.npz`` or a shipped scene name.

    See :class:`SceneIdentity`: the hash is over the decoded content, so the same data in a
    folder and in an ``.npz`` hash the same.
    """
    return scene_identity(scene, scenes_dir).content_hash


def scene_identity(
    scene: Scene | str | os.PathLike[str], scenes_dir: Path | None = None, path: Path | None = None
) -> SceneIdentity:
    """The identity (store name and content hash) of a scene.

    Args:
        scene: a loaded Scene, a scene folder, a native ``.npz`` or a catalogue name
            (looked up as :func:`resolve_scene` does).
        scenes_dir: where catalogue names are looked up before the shipped scenes.
        path: for a loaded Scene, the folder or file it was read from (kept in the record).

    Raises:
        SceneFormatError: the scene cannot be found or does not load.
    """
    if not isinstance(scene, Scene):
        path = resolve_scene(scene, scenes_dir)
        scene = load_npz(path) if path.suffix == ".npz" else load_scene(path)
    digest = hashlib.sha256(CONTENT_HASH_VERSION)
    fields = json.dumps(scene_json_dict(scene), sort_keys=True, separators=(",", ":"))
    _hash_part(digest, b"scene.json", fields.encode())
    _hash_part(digest, b"rgb", np.ascontiguousarray(scene.rgb, dtype=np.uint8))
    _hash_part(digest, b"depth", np.ascontiguousarray(np.nan_to_num(scene.depth, nan=0.0), dtype=np.float32))
    if scene.segmentation is not None:
        _hash_part(digest, b"segmentation", np.ascontiguousarray(scene.segmentation, dtype=np.int32))
    return SceneIdentity(scene.name, digest.hexdigest(), None if path is None else Path(path))


def _hash_part(digest: hashlib._Hash, label: bytes, data: bytes | np.ndarray) -> None:
    """Add one labelled, length-prefixed part (with shape for arrays) to the digest."""
    if isinstance(data, np.ndarray):
        label += f":{data.dtype.str}:{data.shape}".encode()
        data = data.tobytes()
    digest.update(len(label).to_bytes(4, "little") + label)
    digest.update(len(data).to_bytes(8, "little"))
    digest.update(data)


# --------------------------------------------------------------------------- npz


def save_npz(scene: Scene, path: str | os.PathLike[str]) -> Path:
    """Write the lossless native form: float32 depth, all arrays and scene.json fields."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {
        "rgb": scene.rgb,
        "depth": scene.depth,
        "scene_json": np.array(json.dumps(scene_json_dict(scene))),
    }
    if scene.segmentation is not None:
        arrays["segmentation"] = scene.segmentation
    np.savez_compressed(path, **arrays)
    return path


def load_npz(path: str | os.PathLike[str]) -> Scene:
    """Read the native ``.npz`` form written by :func:`save_npz`."""
    path = Path(path)
    if not path.is_file():
        raise SceneFormatError(str(path), "file", "required file is missing")
    _check_size(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError) as exc:
        raise SceneFormatError(path.name, "file", f"expected a GraspLab scene .npz ({exc})") from exc
    for key in ("rgb", "depth", "scene_json"):
        if key not in arrays:
            raise SceneFormatError(path.name, key, "required array is missing")
    if arrays["scene_json"].dtype.kind != "U" or arrays["scene_json"].ndim != 0:
        raise SceneFormatError(path.name, "scene_json", "expected one JSON string")
    data_json = _parse_json(str(arrays["scene_json"]), path.name, "scene_json")
    if not isinstance(data_json, dict):
        raise SceneFormatError(path.name, "scene_json", "expected a JSON object")
    fields = parse_scene_json(data_json, path.parent.resolve(), path.name)
    depth = np.asarray(arrays["depth"])
    if depth.ndim != 2 or depth.dtype.kind not in "fiu":
        raise SceneFormatError(path.name, "depth", f"expected an (H, W) numeric array, got {depth.shape} {depth.dtype}")
    height, width = depth.shape
    if max(height, width) > MAX_IMAGE_SIDE:
        raise SceneFormatError(path.name, "depth", f"expected at most {MAX_IMAGE_SIDE} pixels a side")
    if not np.any(np.isfinite(depth) & (depth > 0)):
        raise SceneFormatError(path.name, "depth", "no valid depth (every pixel is 0 or NaN)")
    return Scene(
        rgb=arrays["rgb"],
        depth=arrays["depth"],
        segmentation=arrays.get("segmentation"),
        **fields,  # type: ignore[arg-type]
    )
