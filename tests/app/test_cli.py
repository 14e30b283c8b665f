"""The `grasplab` CLI as a user runs it: exit codes, one-line errors, no tracebacks."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.app.bad_scenes import BAD_SCENES, expected_error, zero_depth

GRASPLAB = [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()"]


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*GRASPLAB, *args], capture_output=True, text=True, timeout=300, cwd=cwd)


def test_info_on_good_scene(scene_dir: Path) -> None:
    result = run_cli("info", str(scene_dir))
    assert result.returncode == 0, result.stderr
    assert "160 x 120" in result.stdout
    assert "objects      1" in result.stdout


def test_info_json(scene_dir: Path) -> None:
    result = run_cli("info", str(scene_dir), "--json-output")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["image_size"] == [160, 120]
    assert summary["valid_depth_fraction"] == 1.0
    assert summary["depth_range_m"] == [0.55, 0.6]


@pytest.mark.parametrize(
    ("corruption", "expected"),
    [
        (lambda d: (d / "scene.json").write_text("[]"), "scene.json: file: expected a JSON object"),
        (lambda d: (d / "depth.png").unlink(), "depth.png: image: required file is missing"),
    ],
)
def test_info_on_bad_scene(scene_dir: Path, corruption, expected: str) -> None:
    corruption(scene_dir)
    result = run_cli("info", str(scene_dir))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], result.stderr


def assert_one_line_error(result: subprocess.CompletedProcess[str], expected: str) -> None:
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0] == f"grasplab: error: {expected}" or lines[0].startswith(f"grasplab: error: {expected}"), lines[0]


@pytest.mark.parametrize(("label", "corrupt", "expected"), BAD_SCENES, ids=[b[0] for b in BAD_SCENES])
def test_info_refuses_a_malformed_scene_with_one_line(scene_dir: Path, label: str, corrupt, expected: str) -> None:
    expected = expected_error(expected, scene_dir)
    corrupt(scene_dir)
    assert_one_line_error(run_cli("info", str(scene_dir)), expected)


@pytest.mark.parametrize(("label", "corrupt", "expected"), BAD_SCENES, ids=[b[0] for b in BAD_SCENES])
def test_serve_refuses_a_malformed_start_scene_with_one_line(
    scene_dir: Path, tmp_path: Path, label: str, corrupt, expected: str
) -> None:
    expected = expected_error(expected, scene_dir)
    corrupt(scene_dir)
    from tests.app.browser import free_port

    result = run_cli("serve", "--scene", str(scene_dir), "--port", str(free_port()), "--db", str(tmp_path / "l.sqlite"))
    assert_one_line_error(result, expected)


@pytest.mark.parametrize("command", [["plan", "{scene}"], ["label", "{scene}", "--key", "k", "--value", "1", "--labeler", "a"]])
def test_other_commands_refuse_an_all_zero_depth_scene_alike(scene_dir: Path, tmp_path: Path, command: list[str]) -> None:
    zero_depth(scene_dir)
    args = [a.format(scene=scene_dir) for a in command]
    assert_one_line_error(run_cli(*args, cwd=tmp_path), "depth.png: depth: no valid depth")


def test_npz_scenes_are_checked_like_folders(tmp_path: Path, scene_dir: Path) -> None:
    import numpy as np

    from core.scene_io import load_scene, save_npz

    scene = load_scene(scene_dir)
    flat = save_npz(scene.with_depth(np.zeros(scene.shape, np.float32)), tmp_path / "flat.npz")
    assert_one_line_error(run_cli("info", str(flat)), "flat.npz: depth: no valid depth")
    strings = tmp_path / "strings.npz"
    with np.load(save_npz(scene, strings)) as arrays:
        data = {k: arrays[k] for k in arrays.files}
    fields = json.loads(str(data["scene_json"]))
    fields["K"][1][1] = "140"
    data["scene_json"] = np.array(json.dumps(fields))
    np.savez(strings, **data)
    assert_one_line_error(run_cli("info", str(strings)), "strings.npz: K[1][1]: expected a number, got '140'")


def test_shipped_and_generated_scenes_still_load(tmp_path: Path) -> None:
    from core.scene_io import load_scene, shipped_scene_names, static_scenes_dir

    for name in shipped_scene_names():
        assert load_scene(static_scenes_dir() / name).objects, name
    result = run_cli("generate", str(tmp_path), "--kind", "single", "--count", "1", "--seed", "3")
    assert result.returncode == 0, result.stderr
    (folder,) = [Path(line) for line in result.stdout.split()]
    info = run_cli("info", str(folder), "--json-output")
    assert info.returncode == 0, info.stderr
    assert all(o["urdf"].startswith("pybullet_data:") for o in json.loads(info.stdout)["objects"])


def test_unknown_command_and_missing_scene() -> None:
    result = run_cli("frobnicate")
    assert result.returncode == 2 and "unknown command" in result.stderr
    result = run_cli("info", "/no/such/scene")
    assert result.returncode == 2 and "Traceback" not in result.stderr


def test_info_does_not_import_viser_or_pybullet(scene_dir: Path) -> None:
    code = (
        f"import sys; from app.cli import run; run(['info', {str(scene_dir)!r}]);"
        "print('LOADED', 'viser' in sys.modules, 'pybullet' in sys.modules)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert "LOADED False False" in result.stdout, result.stdout + result.stderr


def test_import_and_export_cloud(tmp_path: Path, scene_dir: Path) -> None:
    ply = tmp_path / "cloud.ply"
    result = run_cli("export-cloud", str(scene_dir), str(ply), "--no-filtered")
    assert result.returncode == 0, result.stderr
    out = tmp_path / "imported"
    result = run_cli("import-cloud", str(ply), str(out), "--camera", str(ply.with_suffix(".camera.json")))
    assert result.returncode == 0, result.stderr
    result = run_cli("info", str(out), "--json-output")
    assert json.loads(result.stdout)["valid_depth_fraction"] == 1.0


def test_plan_explain_prints_the_inspector_as_text() -> None:
    from core.features.registry import FEATURE_NAMES

    plan = run_cli("plan", "single_000", "--top", "1", "--sample", "200", "--model", "heuristic")
    assert plan.returncode == 0, plan.stderr
    key = json.loads(plan.stdout)["grasps"][0]["key"]
    result = run_cli("plan", "single_000", "--sample", "200", "--model", "heuristic", "--explain", key)
    assert result.returncode == 0, result.stderr
    text = result.stdout
    assert text.splitlines()[0].split() == ["key", key]
    for name in FEATURE_NAMES:
        assert name in text
    assert "[angle]" in text and "profile depth" in text and "sphere sphere_palm" in text


def test_serve_refuses_a_bad_store_with_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "labels.sqlite"
    bad.write_bytes(b"not an sqlite file at all")
    result = run_cli("serve", "--db", str(bad), "--port", "1", "--sample", "10")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "labels.sqlite" in result.stderr and "SQLite" in result.stderr
    assert bad.read_bytes() == b"not an sqlite file at all"


# --------------------------------------------------------------------------- the README's CLI block

README = Path(__file__).resolve().parents[2] / "README.md"
# The slow commands run with the smallest arguments (appended: the last value of an option wins).
SMALLEST = {
    "simlabel": ["--workers", "1", "--limit", "5", "--trials", "1"],
    "eval": ["--rounds", "1", "--max-attempts", "2"],
}


def readme_cli_block() -> list[list[str]]:
    """The commands of the README's "Command line" sh block, in order, without comments."""
    import shlex

    text = README.read_text(encoding="utf-8")
    section = text[text.index("## Command line") :]
    block = section[section.index("```sh\n") + len("```sh\n") :]
    block = block[: block.index("```")]
    return [shlex.split(line, comments=True) for line in block.splitlines() if line.strip()]


def _check_readme_step(argv: list[str], stdout: str, cwd: Path, key: str) -> None:
    """What each README command must have printed or written."""
    command = argv[1] if argv[1] != "labels" else f"labels {argv[2]}"
    if command == "info":
        assert "scene        packed_000" in stdout
    elif command == "plan" and "--top" in argv:
        assert len(json.loads(stdout)["grasps"]) == 5
    elif command == "plan":
        assert stdout.splitlines()[0].split() == ["key", key]
    elif command == "features":
        from core.features.registry import FEATURE_NAMES

        assert len([line for line in stdout.splitlines() if line[:3].strip().isdigit()]) == len(FEATURE_NAMES)
    elif command == "generate":
        assert len(stdout.split()) == 4 and all((cwd / line / "scene.json").is_file() for line in stdout.split())
    elif command in ("label", "labels redo"):
        assert json.loads(stdout)["current"]["value"] == 2 and (cwd / "labels.sqlite").is_file()
    elif command == "labels undo":
        assert json.loads(stdout)["current"] is None
    elif command == "sim":
        assert "success" in json.loads(stdout)
    elif command == "simlabel":
        assert [s["scene"] for s in json.loads(stdout)["scenes"]] == ["single_000", "packed_000"]
    elif command == "labels stats":
        assert "2 scenes" in stdout.splitlines()[-1] and any(line.startswith("packed_000") for line in stdout.splitlines())
    elif command == "train" and "--save" in argv:
        assert "saving pairwise (picked with --save)" in stdout
        assert json.loads((cwd / "model.json").read_text())["ranker"] == "pairwise"
    elif command == "train":
        assert stdout.startswith("training fit only (fewer than 3 labeled scenes; 2 scenes)")
        assert (cwd / "labels.model.json").is_file()
    elif command == "eval":
        assert (cwd / "out" / "eval").is_dir() and json.loads(stdout)
    else:
        raise AssertionError(f"no check for README command {argv}")


def test_the_readme_command_line_block_runs_in_a_fresh_folder(tmp_path: Path) -> None:
    commands = readme_cli_block()
    assert [c[0] for c in commands] == ["grasplab"] * len(commands)
    key = ""
    ran = []
    for argv in commands:
        if argv[1] == "serve":
            continue
        if "KEY" in argv and not key:
            raise AssertionError(f"{argv}: KEY is used before `plan --top` gave one")
        args = [key if a == "KEY" else a for a in argv[1:]] + SMALLEST.get(argv[1], [])
        result = run_cli(*args, cwd=tmp_path)
        assert result.returncode == 0, f"{argv}: {result.stderr}"
        assert "Traceback" not in result.stderr
        if argv[1] == "plan" and "--top" in argv:
            key = json.loads(result.stdout)["grasps"][0]["key"]
        _check_readme_step(argv, result.stdout, tmp_path, key)
        ran.append(argv[1])
    assert {"label", "labels", "train", "sim", "simlabel", "eval"} <= set(ran)


def test_labels_stats_on_a_missing_store_says_how_to_create_one(tmp_path: Path) -> None:
    result = run_cli("labels", "stats", "labels.sqlite", cwd=tmp_path)
    assert_one_line_error(result, "labels.sqlite: no label store here; create one with `grasplab label SCENE")
    assert not (tmp_path / "labels.sqlite").exists()
