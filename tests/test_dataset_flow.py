"""The dataset flow from the command line: it writes a loadable dataset, skips a broken mesh with its
reason, recomputes nothing on a rerun and only one family when that family's ranges change."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import trimesh
import yaml
from cli_runner import ROOT, CliRunner

from collabot.data.da2 import read_da2
from collabot.data.torch_dataset import LocalGraspDataset

pytestmark = pytest.mark.slow


def _config(tmp_path: Path) -> Path:
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    trimesh.creation.box(extents=[1.4, 0.7, 0.04]).export(meshes / "board.obj")  # scaled by DA²'s rule (> 1)
    colinear = "".join(f"v {i} 0 0\n" for i in range(6)) + "f 1 2 3\nf 2 3 4\nf 3 4 5\nf 4 5 6\n"
    (meshes / "broken.obj").write_text(colinear)  # every face has zero area
    config = yaml.safe_load((ROOT / "configs" / "datasets" / "small.yaml").read_text())
    config["objects"]["families"] = {"table_rect": {"count": 1}, "stool": {"count": 1}}
    config["objects"]["shapenet"] = {"root": str(meshes)}
    config["output_dir"] = str(tmp_path / "dataset")
    path = tmp_path / "dataset.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


def test_dataset_flow_writes_skips_and_caches(tmp_path: Path, run_cli: CliRunner) -> None:
    config = _config(tmp_path)
    first = run_cli("run", config).stdout
    assert "3 objects (1 skipped)" in first
    folder = tmp_path / "dataset"
    manifest = json.loads((folder / "manifest.json").read_text())
    (skipped,) = manifest["skipped"]
    assert skipped["stage"] == "object" and "degenerate" in skipped["reason"]
    board = next(entry for entry in manifest["objects"] if entry["id"] == "shapenet:board")
    assert 0.6 / 1.4 - 1e-9 <= board["scale"] <= 1.0 / 1.4 + 1e-9
    assert manifest["counts"]["samples"] == sum(entry["samples"] for entry in manifest["objects"]) > 0
    assert set(manifest["split"]["train"]).isdisjoint(manifest["split"]["test"])
    train = LocalGraspDataset(folder, "train")
    assert len(train) == manifest["counts"]["train_samples"]
    assert train[0]["points"].shape == (2048, 3)
    for entry in manifest["objects"]:
        grasps = read_da2(folder / entry["grasps_file"]).grasps
        assert len(grasps) == entry["grasps"] and (folder / entry["mesh_file"]).is_file()

    second = run_cli("run", config).stdout
    assert "nothing recomputed" in second

    # one family's ranges change: its object, annotation, views (one task for both) and the assembly recompute
    third = run_cli("run", config, "--set", "objects.families.stool.ranges.seat_height_m=[0.5,0.55]").stdout
    assert "4 completed" in third, third
