"""The prepared store: views read back as written, runs contiguous, info and errors that say what to do."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from surfclass.datasets.store import MANIFEST, PreparedDataset, dataset_info, prepare
from surfclass.errors import ConfigError
from tests.datasets.borealtc_fixtures import prepared_borealtc_fixture


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return prepared_borealtc_fixture(tmp_path_factory.mktemp("store"), runs_per_class=2, seconds=12)


def test_views_hold_contiguous_runs_with_bounds_and_labels(work: Path) -> None:
    prepared = PreparedDataset.open("borealtc", work)
    view = prepared.view("pro")
    assert view is prepared.view("pro")  # read once
    frame = pd.read_parquet(prepared.path / prepared.manifest["views"]["pro"]["file"])
    assert len(view.frame) == len(frame) == int(view.run_bounds[-1, 1]) == prepared.manifest["views"]["pro"]["rows"]
    for (start, stop), run in zip(view.run_bounds, view.run_ids, strict=True):
        assert (view.run[start:stop] == run).all()
        assert prepared.manifest["runs"][run]["views"]["pro"]["rows"] == stop - start
        assert (
            prepared.classes[view.run_labels()[list(view.run_ids).index(run)]]
            == prepared.manifest["runs"][run]["label"]
        )
    assert len(set(view.run_ids)) == len(view.run_ids) == 10  # 5 classes × 2 runs, each in one block


def test_array_is_float32_contiguous_in_the_asked_order_and_names_unknown_columns(work: Path) -> None:
    view = PreparedDataset.open("borealtc", work).view("pro")
    array = view.array(["curR", "curL"])
    assert array.dtype == np.float32 and array.flags.c_contiguous and array.shape == (len(view.frame), 2)
    np.testing.assert_array_equal(array[:, 1], view.frame["curL"].to_numpy(np.float32))
    with pytest.raises(ConfigError, match=r"view 'pro' of 'borealtc' has no column\(s\) wx; available: .*curL"):
        view.array(["curL", "wx"])


def test_feature_views_and_info_agree_with_the_manifest(work: Path) -> None:
    prepared = PreparedDataset.open("borealtc", work)
    view, features = prepared.feature_view("set_6")
    assert view.name == "imu" and features.view == "imu"
    info = dataset_info(prepared)
    assert info["runs"] == len(prepared.manifest["runs"]) and info["classes"] == prepared.classes
    for name, record in info["views"].items():
        assert sum(c["rows"] for c in record["classes"].values()) == record["rows"] == len(prepared.view(name).frame)
        assert sum(c["runs"] for c in record["classes"].values()) == record["runs"]
    assert info["prepared"]["fingerprint"] == prepared.fingerprint and len(prepared.fingerprint) == 64


def test_open_says_what_to_do(work: Path, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"dataset 'kedzierski-4w' is not prepared in .*; run `surfclass prepare"):
        PreparedDataset.open("kedzierski-4w", work)
    with pytest.raises(ConfigError, match="or pass --workdir \\(or set \\$SURFCLASS_WORKDIR\\) to the work directory"):
        PreparedDataset.open("kedzierski-4w", work)
    with pytest.raises(
        ConfigError,
        match=r"a spec dataset is known once prepared .* none named 'no-such-robot' is prepared in .*--workdir",
    ):
        PreparedDataset.open("no-such-robot", work)
    with pytest.raises(ConfigError, match=f"holds no prepared dataset \\(no {MANIFEST}\\)"):
        PreparedDataset(tmp_path)
    prepared = PreparedDataset.open("borealtc", work)
    with pytest.raises(ConfigError, match="has no view 'grid'; views: pro, imu"):
        prepared.view("grid")


def test_an_unchanged_source_is_up_to_date_and_a_changed_file_rebuilds(tmp_path: Path) -> None:
    work = prepared_borealtc_fixture(tmp_path, runs_per_class=2, seconds=12)
    source = tmp_path / "src"
    before = json.loads((work / "prepared" / "borealtc" / MANIFEST).read_text())
    assert prepare("borealtc", source=source, workdir=work, progress=False).status == "up-to-date"
    pro = source / "SNOW" / "pro_00.csv"
    frame = pd.read_csv(pro)
    frame.loc[3, "curL"] += 1.0
    frame.to_csv(pro, index=False)
    result = prepare("borealtc", source=source, workdir=work, progress=False)
    after = PreparedDataset(result.path)
    assert result.status == "prepared" and after.fingerprint != before["fingerprint"]
    assert prepare("borealtc", source=source, workdir=work, progress=False, force=True).status == "prepared"
    assert PreparedDataset(result.path).fingerprint == after.fingerprint  # the same inputs, the same fingerprint


def test_a_second_prepare_of_the_same_dataset_is_refused_while_one_runs(tmp_path: Path) -> None:
    from surfclass.locks import exclusive
    from tests.datasets.borealtc_fixtures import write_borealtc_fixture

    source = write_borealtc_fixture(tmp_path / "src", runs_per_class=2, seconds=6)
    lock = tmp_path / "w" / ".locks" / "prepare-borealtc.lock"
    with exclusive(lock, "held by the test", "-"), pytest.raises(ConfigError, match="is being prepared in"):
        prepare("borealtc", source=source, workdir=tmp_path / "w", progress=False)
    assert prepare("borealtc", source=source, workdir=tmp_path / "w", progress=False).status == "prepared"
