"""Splits: partition, stratification, determinism, the runs protocol, guard gaps, scaling, errors."""

import numpy as np
import pytest

from surfclass.datasets.store import PreparedDataset, prepare
from surfclass.errors import ConfigError, DataError
from surfclass.splits import ROLES, Split, SplitConfig, get_split, make_split, split_path
from surfclass.splits.scaling import fit_scaler, scale, scaler_from_dict, scaler_to_dict
from tests.datasets.borealtc_fixtures import write_borealtc_fixture


def test_paper_chunks_partition_every_row_once(borealtc):
    split = make_split(borealtc, "imu", SplitConfig(chunk_seconds=1.0))
    view = borealtc.view("imu")
    counts = np.zeros(len(view.frame), dtype=int)
    for role in ("train", "val", "test"):
        counts[split.rows(role)] += 1
    assert (counts == 1).all()
    # chunks never cross a run and are 100 rows (1 s at 100 Hz) except the last of each run
    chunks = split.chunks
    assert (view.run[chunks["start"]] == view.run[chunks["stop"] - 1]).all()
    lengths = chunks["stop"] - chunks["start"]
    last = chunks.groupby("run")["chunk"].transform("max") == chunks["chunk"]
    assert (lengths[~last] == 100).all() and (lengths[last] <= 100).all()


def test_paper_split_is_stratified_and_seeded(borealtc):
    config = SplitConfig(chunk_seconds=10.0, seed=3)
    split = make_split(borealtc, "pro", config)
    chunks = split.chunks
    for label, group in chunks.groupby("label"):
        share = (group["subset"] == "test").mean()
        assert share == pytest.approx(0.2, abs=0.03), label
    again = make_split(borealtc, "pro", config)
    assert again.chunks.equals(split.chunks)
    other = make_split(borealtc, "pro", SplitConfig(chunk_seconds=10.0, seed=4))
    assert not other.chunks["subset"].equals(split.chunks["subset"])


def test_proxy_is_drawn_from_non_test_chunks(borealtc):
    split = make_split(borealtc, "imu", SplitConfig(chunk_seconds=10.0, proxy_fraction=0.4))
    chunks = split.chunks
    proxy = chunks[chunks["proxy"] != ""]
    assert (proxy["subset"] != "test").all()
    assert len(proxy) / (chunks["subset"] != "test").sum() == pytest.approx(0.4, abs=0.01)
    assert (proxy["proxy"] == "proxy_val").mean() == pytest.approx(0.2, abs=0.02)


def test_runs_protocol_shares_no_run(borealtc):
    split = make_split(borealtc, "imu", SplitConfig(protocol="runs"))
    view = borealtc.view("imu")
    runs = {role: set(view.run[split.rows(role)]) for role in ("train", "val", "test")}
    assert not runs["train"] & runs["test"] and not runs["train"] & runs["val"] and not runs["val"] & runs["test"]
    assert set().union(*runs.values()) == set(view.run_ids)
    test_labels = {borealtc.manifest["runs"][r]["label"] for r in runs["test"]}
    assert test_labels == set(borealtc.classes)  # every class is tested
    np.testing.assert_array_equal(split.segments("proxy_train"), split.segments("train"))


def test_guard_gap_separates_subsets(borealtc):
    split = make_split(borealtc, "imu", SplitConfig(chunk_seconds=10.0, gap_seconds=2.0))
    assert split.gap_rows == 200
    view = borealtc.view("imu")
    role_of = np.full(len(view.frame), "", dtype=object)
    for role in ("train", "val", "test"):
        role_of[split.rows(role)] = role
    chunks = split.chunks
    for (_, a), (_, b) in zip(chunks.iloc[:-1].iterrows(), chunks.iloc[1:].iterrows(), strict=True):
        if a["run"] == b["run"] and a["subset"] != b["subset"]:
            assert (role_of[b["start"] : min(b["start"] + 200, b["stop"])] == "").all()
            assert b["stop"] - b["start"] <= 200 or role_of[b["start"] + 200] == b["subset"]
            assert role_of[a["stop"] - 1] == a["subset"]
    no_gap = make_split(borealtc, "imu", SplitConfig(chunk_seconds=10.0))
    assert len(split.rows("train")) < len(no_gap.rows("train"))


def test_scaler_is_fitted_on_training_rows_only(borealtc):
    view, spec = borealtc.feature_view("set_2")
    split = make_split(borealtc, "pro", SplitConfig())
    data = view.array(spec.columns)
    train = split.rows("train")
    scaler = fit_scaler(data, train)
    np.testing.assert_allclose(scaler.mean_, data[train].astype(np.float64).mean(axis=0), rtol=1e-9)
    assert not np.allclose(scaler.mean_, data.astype(np.float64).mean(axis=0), rtol=1e-4)
    scaled = scale(scaler, data)
    assert scaled.dtype == np.float32 and scaled.flags.c_contiguous
    np.testing.assert_allclose(scaled[train].mean(axis=0), 0, atol=1e-4)
    restored = scaler_from_dict(scaler_to_dict(scaler, spec.columns))
    np.testing.assert_allclose(scale(restored, data), scaled)


def test_saved_split_is_reused(borealtc):
    config = SplitConfig(chunk_seconds=5.0, seed=11)
    first = get_split(borealtc, "pro", config)
    path = split_path(borealtc, first)
    assert path.is_file()
    stamp = path.stat().st_mtime_ns
    second = get_split(borealtc, "pro", config)
    assert second.chunks.equals(first.chunks) and path.stat().st_mtime_ns == stamp
    assert Split.from_dict(first.to_dict()).key == first.key


def test_too_few_chunks_for_a_stratified_split(tmp_path):
    source = write_borealtc_fixture(tmp_path / "src", runs_per_class=1, seconds=4)
    prepared = PreparedDataset(prepare("borealtc", source=source, workdir=tmp_path / "w", progress=False).path)
    with pytest.raises(DataError, match="class 'asphalt' has only 1 runs in view 'pro'; a stratified split needs"):
        make_split(prepared, "pro", SplitConfig(protocol="runs"))
    with pytest.raises(DataError, match="class 'asphalt' has only 1 chunks in view 'imu'"):
        make_split(prepared, "imu", SplitConfig(chunk_seconds=10.0))


def test_bad_config_and_role():
    with pytest.raises(ConfigError, match="unknown protocol 'loso'"):
        SplitConfig(protocol="loso")
    with pytest.raises(ConfigError, match="test_fraction must be between 0 and 1"):
        SplitConfig(test_fraction=1.5)
    assert "proxy_val" in ROLES


def test_split_tags_name_what_differs_from_the_default():
    assert SplitConfig().tag == "" and SplitConfig(protocol="runs").tag == ""
    assert SplitConfig(chunk_seconds=2.0).tag == "chunk2s"
    assert SplitConfig(chunk_seconds=2.5, seed=7).tag == "chunk2.5s-seed7"
    other = SplitConfig(gap_seconds=1.0).tag
    assert len(other) == 8 and other != SplitConfig(gap_seconds=2.0).tag


@pytest.mark.parametrize("protocol", ["paper", "runs"])
def test_cross_fit_folds_validate_every_non_test_unit_once_and_keep_the_test_set(borealtc, protocol):
    base = SplitConfig(protocol=protocol)
    plain = make_split(borealtc, "pro", base)
    folds = [make_split(borealtc, "pro", config) for config in base.cross_fit_configs(4)]
    unit = "run" if protocol == "runs" else "chunk_id"
    chunks = plain.chunks.assign(chunk_id=np.arange(len(plain.chunks)))
    development = set(chunks.loc[chunks["subset"] != "test", unit])
    seen = []
    for fold in folds:
        assert fold.chunks["subset"].eq("test").equals(plain.chunks["subset"].eq("test"))  # one test set
        subset = fold.chunks["subset"].to_numpy()
        val_units = set(chunks.loc[subset == "val", unit])
        assert set(chunks.loc[subset == "train", unit]) == development - val_units
        seen.extend(val_units)
        per_class = fold.chunks[subset == "val"].groupby("label").size()
        assert len(per_class) == len(borealtc.classes)  # stratified: every class in every fold
    assert sorted(seen) == sorted(development)  # each non-test chunk (or run) validates exactly once
    counts = [int((f.chunks["subset"] == "val").sum()) for f in folds]
    assert max(counts) - min(counts) <= len(borealtc.classes)
    if protocol == "runs":  # no run in two subsets of a fold
        for fold in folds:
            assert fold.chunks.groupby("run")["subset"].nunique().max() == 1


def test_cross_fit_configs_are_named_keyed_and_checked():
    configs = SplitConfig().cross_fit_configs(3)
    assert [c.tag for c in configs] == ["fold0of3", "fold1of3", "fold2of3"]
    assert "val_folds" not in SplitConfig().to_dict() and configs[1].to_dict()["val_fold"] == 1
    assert SplitConfig(**configs[2].to_dict()) == configs[2]
    with pytest.raises(ConfigError, match="val_folds must be 0 \\(off\\) or at least 2, got 1"):
        SplitConfig(val_folds=1)
    with pytest.raises(ConfigError, match="val_fold must be in 0 … 2, got 3"):
        SplitConfig(val_folds=3, val_fold=3)


def test_too_few_units_of_a_class_for_the_folds(borealtc):
    with pytest.raises(DataError, match=r"class '\w+' has only \d+ non-test runs in view 'pro'; 20 stratified folds"):
        make_split(borealtc, "pro", SplitConfig(protocol="runs", val_folds=20))


@pytest.mark.parametrize("protocol", ["kfold", "runs-kfold"])
def test_kfold_tests_every_row_once_stratified_and_grouped(borealtc, protocol):
    configs = SplitConfig(protocol=protocol, chunk_seconds=5.0).test_fold_configs()
    assert [c.fold for c in configs] == [0, 1, 2, 3, 4] and configs[2].tag == "test2of5-chunk5s"
    view = borealtc.view("pro")
    tested = np.zeros(len(view.frame), dtype=int)
    for config in configs:
        split = make_split(borealtc, "pro", config)
        for role in ("train", "val"):
            assert not np.intersect1d(split.rows("test"), split.rows(role)).size
        tested[split.rows("test")] += 1
        chunks = split.chunks
        test_share = chunks[chunks["subset"] == "test"].groupby("label").size()
        assert len(test_share) == len(borealtc.classes)  # every class in every test fold
        if protocol == "runs-kfold":
            assert chunks.groupby("run")["subset"].nunique().max() == 1  # no run in two subsets
            runs = {r: set(view.run[split.rows(r)]) for r in ("train", "val", "test")}
            assert not runs["train"] & runs["test"] and not runs["val"] & runs["test"]
        else:
            share = (chunks["subset"] == "test").mean()
            assert share == pytest.approx(0.2, abs=0.02)
        proxy = chunks[chunks["proxy"] != ""]
        assert (proxy["subset"] != "test").all()
    assert (tested == 1).all()  # every row is tested exactly once across the folds


def test_kfold_options_are_checked_and_keys_of_other_protocols_stay():
    assert "folds" not in SplitConfig().to_dict() and SplitConfig(protocol="kfold").to_dict()["folds"] == 5
    with pytest.raises(ConfigError, match="folds and fold apply to the kfold and runs-kfold protocols, not 'paper'"):
        SplitConfig(folds=3)
    with pytest.raises(ConfigError, match="fold must be in 0 … 2, got 3"):
        SplitConfig(protocol="kfold", folds=3, fold=3)
    with pytest.raises(ConfigError, match="protocol 'runs' has no test folds"):
        SplitConfig(protocol="runs").test_fold_configs()


def test_summary_counts_windows_and_the_chunks_too_short_for_one(borealtc):
    split = make_split(borealtc, "pro", SplitConfig(chunk_seconds=5.0))
    summary = split.summary(borealtc.classes, seq_len=20)  # 5-s chunks at 6.5 Hz: 32 rows, the last of a run fewer
    for role in ("train", "val", "test"):
        segments = split.segments(role)
        lengths = segments[:, 1] - segments[:, 0]
        assert sum(e["short"] for e in summary[role].values()) == int((lengths < 20).sum())
        assert sum(e["windows"] for e in summary[role].values()) == int(np.maximum(lengths - 19, 0).sum())
    assert sum(e["short"] for r in ("train", "val", "test") for e in summary[r].values()) > 0
    assert "short" not in split.summary(borealtc.classes)["train"]["ice"]


def test_the_guard_gap_is_part_of_a_runs_identity():
    from surfclass.training import TrainConfig

    plain = TrainConfig(dataset="borealtc", model="cnn", features="set_1")
    gapped = TrainConfig(dataset="borealtc", model="cnn", features="set_1", split=SplitConfig(gap_seconds=1.0))
    assert plain.run_name() != gapped.run_name() and gapped.split.tag != ""


@pytest.mark.parametrize("protocol", ["paper", "runs"])
def test_calibration_chunks_are_set_aside_from_the_non_test_part(borealtc, protocol):
    chunk_seconds = 5.0 if protocol == "paper" else 10.0
    plain = make_split(borealtc, "pro", SplitConfig(protocol=protocol, chunk_seconds=chunk_seconds))
    config = SplitConfig(protocol=protocol, chunk_seconds=chunk_seconds, calibration_fraction=0.25)
    split = make_split(borealtc, "pro", config)
    chunks = split.chunks
    # the same test set; a stratified quarter of the rest calibrates, disjoint from train and validation
    assert chunks["subset"].eq("test").equals(plain.chunks["subset"].eq("test"))
    unit = "run" if protocol == "runs" else "chunk"
    held = chunks[chunks["subset"] == "calibration"]
    development = chunks[chunks["subset"] != "test"]
    if protocol == "runs":
        held, development = held.drop_duplicates("run"), development.drop_duplicates("run")
    for label, group in development.groupby("label"):
        share = (group["subset"] == "calibration").mean()
        assert share == pytest.approx(0.25, abs=0.15), (unit, label)
    assert len(held) == pytest.approx(0.25 * len(development), abs=len(borealtc.classes))
    view = borealtc.view("pro")
    counts = np.zeros(len(view.frame), dtype=int)
    for role in ("train", "val", "test", "calibration"):
        counts[split.rows(role)] += 1
    assert (counts == 1).all()
    if protocol == "runs":  # no run in two subsets
        runs = {role: set(view.run[split.rows(role)]) for role in ("train", "val", "calibration")}
        assert not runs["calibration"] & (runs["train"] | runs["val"])
    assert split.roles == ROLES and "calibration" not in plain.roles
    assert config.calibration_role == "calibration" and plain.config.calibration_role == "val"
    assert "calibration" in split.summary(borealtc.classes) and "calibration" not in plain.summary(borealtc.classes)


def test_calibration_fraction_is_checked_and_named_only_when_set():
    assert "calibration_fraction" not in SplitConfig().to_dict()
    assert SplitConfig(calibration_fraction=0.1).to_dict()["calibration_fraction"] == 0.1
    assert SplitConfig(calibration_fraction=0.1).tag != "" and SplitConfig().tag == ""
    with pytest.raises(ConfigError, match=r"calibration_fraction must be in \[0, 1\), got 1.0"):
        SplitConfig(calibration_fraction=1.0)
