"""Cache records are read only when they are plain JSON naming intact artifacts, and locks left by a
killed process are broken: ``tasks.records`` on files written here, no Prefect server needed."""

from __future__ import annotations

import json
import os
import pickle
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from prefect.settings import PREFECT_RESULTS_LOCAL_STORAGE_PATH, temporary_settings

from collabot.store import ArtifactStore
from tasks.records import CheckedRecords, RecordLocks

KEY = "0" * 64
DECODER = "prefect.serializers.prefect_json_object_decoder"


class Planted:
    """A pickle that creates ``marker`` when it is loaded."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def metadata(result_file: Path, **serializer: str) -> bytes:
    """Record metadata as Prefect's JSON serializer writes it, with ``serializer`` fields replaced."""
    fields = {"type": "json", "jsonlib": "json", "object_encoder": "prefect.serializers.prefect_json_object_encoder",
              "object_decoder": DECODER, "dumps_kwargs": {}, "loads_kwargs": {}, **serializer}
    return json.dumps({"storage_key": str(result_file), "expiration": None, "serializer": fields,
                       "prefect_version": "3.9.4", "storage_block_id": None}).encode()


@pytest.fixture
def records(tmp_path: Path) -> CheckedRecords:
    return CheckedRecords(basepath=str(tmp_path / "records"))


def plant(records: CheckedRecords, content: bytes) -> None:
    records.write_path(KEY, content)


def test_a_record_naming_an_intact_artifact_is_read(tmp_path, records):
    artifact = ArtifactStore(tmp_path / "artifacts").run("scene", lambda: {"seed": 3})
    (tmp_path / "result").write_text(json.dumps(artifact))
    plant(records, metadata(tmp_path / "result"))
    assert json.loads(records.read_path(KEY))["storage_key"] == str(tmp_path / "result")


@pytest.mark.parametrize("damage", ["edit", "truncate", "delete"])
def test_a_record_whose_artifact_was_damaged_is_absent(tmp_path, records, caplog, damage):
    artifact = Path(ArtifactStore(tmp_path / "artifacts").run("scene", lambda: {"seed": 3}))
    (tmp_path / "result").write_text(json.dumps([artifact.as_posix()]))
    plant(records, metadata(tmp_path / "result"))
    if damage == "edit":
        artifact.write_text(artifact.read_text().replace("3", "4"))
    elif damage == "truncate":
        artifact.write_bytes(artifact.read_bytes()[:5])
    else:
        artifact.unlink()
    with pytest.raises(ValueError, match="cache record"):
        records.read_path(KEY)
    (line,) = [r.getMessage() for r in caplog.records if r.name == "tasks.records"]
    assert line.startswith(f"cache record {KEY[:12]} ignored") and str(artifact) in line


def test_a_planted_pickle_record_is_never_loaded(tmp_path, records):
    marker = tmp_path / "ran"
    plant(records, pickle.dumps(Planted(marker)))
    with pytest.raises(ValueError, match="not a JSON cache record"):
        records.read_path(KEY)
    assert not marker.exists()


def test_a_planted_pickle_result_is_never_loaded(tmp_path, records):
    marker = tmp_path / "ran"
    (tmp_path / "result").write_bytes(pickle.dumps(Planted(marker)))
    plant(records, metadata(tmp_path / "result"))
    with pytest.raises(ValueError, match="not JSON"):
        records.read_path(KEY)
    assert not marker.exists()


@pytest.mark.parametrize("serializer", [{"type": "pickle"}, {"object_decoder": "os.system"}, {"jsonlib": "pickle"},
                                        {"loads_kwargs": {"object_hook": "os.system"}}])
def test_a_json_record_naming_other_code_to_decode_with_is_refused(tmp_path, records, serializer):
    (tmp_path / "result").write_text('"a"')
    plant(records, metadata(tmp_path / "result", **serializer))
    with pytest.raises(ValueError, match="serializer"):
        records.read_path(KEY)


def test_a_result_naming_a_type_to_import_is_refused(tmp_path, records):
    (tmp_path / "result").write_text(json.dumps({"paths": [{"__class__": "subprocess.Popen", "data": ["touch"]}]}))
    plant(records, metadata(tmp_path / "result"))
    with pytest.raises(ValueError, match="names Python types"):
        records.read_path(KEY)


def test_records_are_written_whole(tmp_path, records):
    plant(records, b'{"a": 1}')
    assert [p.name for p in (tmp_path / "records").iterdir()] == [KEY]  # no temporary left beside it


@pytest.fixture
def locks(tmp_path: Path):
    with temporary_settings({PREFECT_RESULTS_LOCAL_STORAGE_PATH: tmp_path / "results"}):
        yield RecordLocks()


def test_a_lock_is_held_by_this_process_until_released(tmp_path, locks):
    assert locks.acquire_lock(KEY, "txn-1")
    assert locks.is_locked(KEY) and locks.is_lock_holder(KEY, "txn-1") and not locks.is_lock_holder(KEY, "txn-2")
    stored = json.loads((tmp_path / "results" / "locks" / f"{KEY}.lock").read_text())
    assert stored["holder"] == f"{socket.gethostname()}:{os.getpid()}:txn-1"
    locks.release_lock(KEY, "txn-1")
    locks.release_lock(KEY, "txn-1")  # a second release (the enclosing transaction's) is harmless
    assert not locks.is_locked(KEY)


def test_a_lock_left_by_a_killed_process_is_broken(tmp_path, locks):
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    folder = tmp_path / "results" / "locks"
    folder.mkdir(parents=True)
    holder = f"{socket.gethostname()}:{int(gone.stdout)}:txn-1"
    (folder / f"{KEY}.lock").write_text(json.dumps({"holder": holder, "expiration": None}))
    assert not locks.is_locked(KEY, use_cache=False)
    assert locks.acquire_lock(KEY, "txn-2", acquire_timeout=1)


def test_a_lock_of_a_live_process_or_of_another_host_holds(tmp_path, locks):
    folder = tmp_path / "results" / "locks"
    folder.mkdir(parents=True)
    for holder in (f"{socket.gethostname()}:{os.getppid()}:txn-1", "another-host:1:txn-1"):
        (folder / f"{KEY}.lock").write_text(json.dumps({"holder": holder, "expiration": None}))
        assert locks.is_locked(KEY, use_cache=False)
        assert not locks.acquire_lock(KEY, "txn-2", acquire_timeout=0.3)


def test_a_half_written_lock_counts_as_held(tmp_path, locks):
    folder = tmp_path / "results" / "locks"
    folder.mkdir(parents=True)
    (folder / f"{KEY}.lock").write_bytes(b"")
    assert locks.is_locked(KEY, use_cache=False)
