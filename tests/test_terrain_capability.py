"""The terrain capability (``training.capability --task traverse``): a success table of types ×
levels, its heatmap, and bad arguments refused before anything runs."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
import yaml

from wheelleg.training import capability
from wheelleg.training.validation import ConfigError

TYPES, LEVELS = ["slope_up", "stairs_up"], [1, 6]
# tiles off the map's outer edge (the first type column and level row): there the robot may start
# heading off the map, which ends the episode before it crosses the border ring


def png_size(path) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk, after checking the signature."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR", "not a PNG"
    return struct.unpack(">II", data[16:24])


@pytest.fixture(scope="module")
def scripted_table(tmp_path_factory):
    out = tmp_path_factory.mktemp("cap")
    heatmap, js = out / "heat.png", out / "cap.json"
    capability.main(["scripted:command_drive", "--task", "traverse", "--types", *TYPES, "--levels",
                     *map(str, LEVELS), "--episodes", "1", "--seed", "11", "--heatmap", str(heatmap),
                     "--json", str(js)])
    return heatmap, json.loads(js.read_text())


def test_the_table_has_a_rate_per_type_and_level(scripted_table, capsys):
    _, result = scripted_table
    table = result["success_by_type"]
    assert list(table) == TYPES and result["levels"] == LEVELS and result["episodes"] == 1
    for rates in table.values():
        assert len(rates) == len(LEVELS)
        assert all(r in (0.0, 1.0) for r in rates)  # one episode per cell
    cells = result["cells"]
    assert [(c["terrain_type"], c["level"]) for c in cells] == [(t, lv) for t in TYPES for lv in LEVELS]
    for c in cells:
        assert table[c["terrain_type"]][LEVELS.index(c["level"])] == c["success_rate"]
        assert c["speed_tracking_rms"] >= 0 and "peak_wheel_force_weights" in c
    # the legs-locked baseline drives up the 3° slope of level 1 at 1 m/s; the 0.15 m rises of the
    # level-6 stairs are 1.5 wheel radii, more than it climbs
    assert table["slope_up"][0] == 1.0
    assert table["stairs_up"][1] == 0.0


def test_the_heatmap_is_a_png(scripted_table):
    heatmap, _ = scripted_table
    width, height = png_size(heatmap)
    assert width > 100 and height > 100 and heatmap.stat().st_size > 2000


def test_the_function_returns_the_table_and_prints_it(tmp_path, capsys):
    table, rows = capability.terrain_capability("scripted:command_drive", episodes=1, seed=3, levels=[1],
                                                types=["flat"], command=(0.8, 0.0))
    assert table == {"flat": [rows[0]["success_rate"]]} and 0.0 <= table["flat"][0] <= 1.0
    out = capsys.readouterr().out
    assert "[1/1] flat" in out  # the progress line of the cell
    lines = out.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("type"))
    assert lines[header].split()[-1] == "1" and lines[header + 1].split() == ["flat", f"{table['flat'][0]:.2f}"]


def test_plot_heatmap_marks_cells_without_episodes(tmp_path):
    path = capability.plot_heatmap({"flat": [1.0, None], "ditch": [0.5, 0.0]}, [0, 9], tmp_path / "h.png")
    assert png_size(path)[0] > 100


@pytest.mark.parametrize("kwargs, needle", [
    ({"types": ["lava"]}, "types[0]"),
    ({"types": []}, "types"),
    ({"types": ["flat", "flat"]}, "types"),
    ({"levels": [10]}, "levels[0]"),
    ({"levels": [0, -1]}, "levels[1]"),
    ({"levels": []}, "levels"),
    ({"levels": [1.5]}, "levels[0]"),
    ({"episodes": 0}, "episodes"),
    ({"seed": -1}, "seed"),
    ({"command": (float("nan"), 0.0)}, "command[0]"),
    ({"command": (1.0,)}, "command"),
    ({"heatmap": "/nonexistent-folder/h.png"}, "heatmap"),
    ({"env_kwargs": {"start_level": 3}}, "env_kwargs"),  # a cell's own: it would silently win
])
def test_bad_arguments_raise_config_error_naming_them(kwargs, needle, monkeypatch):
    def refuse(*args, **kw):
        raise AssertionError("evaluated before the arguments were checked")

    monkeypatch.setattr(capability, "evaluate_dir", refuse)
    with pytest.raises(ConfigError) as exc:
        capability.terrain_capability("scripted:command_drive", **kwargs)
    assert needle in str(exc.value)


def test_a_policy_of_another_task_is_refused(tmp_path):
    (tmp_path / "config.yml").write_text(yaml.safe_dump({"env_id": "WheelLeg/Turn-v0"}))
    (tmp_path / "policy.pt").write_bytes(b"never read")
    with pytest.raises(ConfigError, match="needs one for WheelLeg/Traverse-v0"):
        capability.terrain_capability(tmp_path, episodes=1)


@pytest.mark.parametrize("argv, needle", [
    (["--task", "traverse", "--types", "lava"], "--types"),
    (["--task", "traverse", "--levels", "10"], "--levels"),
    (["--task", "traverse", "--levels", "x"], "--levels"),
    (["--task", "traverse", "--episodes", "0"], "--episodes"),
    (["--task", "traverse", "--command", "1.0"], "--command"),
    (["--task", "traverse", "--heights", "0.1"], "--heights"),
    (["--task", "traverse", "--bar", "0.5"], "--bar"),
    (["--task", "traverse", "--heatmap", "/nonexistent-folder/h.png"], "--heatmap"),
    (["--task", "traverse", "--env-kwargs", "[1]"], "--env-kwargs"),
    (["--task", "traverse", "--env-kwargs", '{"curriculum": true}'], "env_kwargs"),
    (["--task", "step_climb", "--levels", "1"], "--levels"),
    (["--task", "turn"], "--task"),
    (["--levels", "1"], "--levels"),  # scripted without --task: the step capability, as before
])
def test_bad_flags_exit_with_status_2(argv, needle, capsys, monkeypatch):
    monkeypatch.setattr(capability, "evaluate_dir", lambda *a, **k: pytest.fail("ran episodes"))
    with pytest.raises(SystemExit) as exit_:
        capability.main(["scripted:command_drive", *argv])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and needle in err.split("error:", 1)[-1], err


def test_a_traverse_policy_folder_takes_the_terrain_capability(tmp_path, monkeypatch, capsys):
    (tmp_path / "config.yml").write_text(yaml.safe_dump({"env_id": "WheelLeg/Traverse-v0"}))
    (tmp_path / "policy.pt").write_bytes(b"never read")
    calls = []

    def fake(policy_dir, episodes, seed, env_kwargs=None, task=None, trust_pickle=False, **kw):
        calls.append(env_kwargs)
        level = env_kwargs["start_level"]
        return {"success_rate": level / 10, "mean_return": 0.0, "speed_tracking_rms": 0.1,
                "yaw_rate_tracking_rms": 0.0, **{k: None for k in capability.METRIC_KEYS}}

    monkeypatch.setattr(capability, "evaluate_dir", fake)
    out = tmp_path / "cap.json"
    capability.main([str(tmp_path), "--types", "boxes", "ditch", "--levels", "2", "4", "--command", "0.7", "-0.3",
                     "--json", str(out)])
    result = json.loads(out.read_text())
    assert result["success_by_type"] == {"boxes": [0.2, 0.4], "ditch": [0.2, 0.4]}
    assert len(calls) == 4 and calls[0] == {"terrain_types": ["boxes"], "start_level": 2, "curriculum": False,
                                            "speed_range": [0.7, 0.7], "yaw_rate_range": [-0.3, -0.3],
                                            "zero_command_prob": 0.0, "end_on_success": True, "randomize": False}
    with pytest.raises(SystemExit) as exit_:  # a folder's task is its config's: another --task is refused
        capability.main([str(tmp_path), "--task", "step_climb"])
    assert exit_.value.code == 2 and "--task step_climb" in capsys.readouterr().err
    assert np.isfinite(result["cells"][0]["speed_tracking_rms"])


def test_env_kwargs_reach_every_cell_under_the_pinned_ones(monkeypatch):
    seen = []

    def record(policy_dir, episodes, seed, env_kwargs=None, **kw):
        seen.append(env_kwargs)
        return {"success_rate": 1.0, "mean_return": 0.0, "speed_tracking_rms": 0.0, "yaw_rate_tracking_rms": 0.0,
                **{k: 0.0 for k in capability.METRIC_KEYS}}

    monkeypatch.setattr(capability, "evaluate_dir", record)
    capability.terrain_capability("scripted:terrain_drive", episodes=1, levels=[2], types=["flat", "ditch"],
                                  env_kwargs={"action_filter_hz": 4.0})
    assert [(k["action_filter_hz"], k["terrain_types"], k["start_level"], k["curriculum"]) for k in seen] == \
        [(4.0, ["flat"], 2, False), (4.0, ["ditch"], 2, False)]
