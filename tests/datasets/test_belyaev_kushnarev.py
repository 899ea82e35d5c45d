"""Belyaev–Kushnarev loader on synthetic files in the documented format (bk_fixtures)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from surfclass.datasets import get_dataset, get_loader
from surfclass.datasets.sources.belyaev_kushnarev import BelyaevKushnarevLoader, derive_energy_features, motor_models
from surfclass.datasets.store import PreparedDataset, prepare
from surfclass.errors import DataError
from surfclass.features.kalman import kalman_filter
from tests.datasets.bk_fixtures import SPEED_SCALE, SURFACES, write_bk_fixture

NAME = "belyaev-kushnarev"
DEFINITION = get_dataset(NAME)
C_E, R_A, I_NL = 0.0501, 5.3351, 0.17


@pytest.fixture(scope="module")
def fixture_dir(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, pd.DataFrame]]:
    folder = tmp_path_factory.mktemp("bk") / "source"
    return folder, write_bk_fixture(folder)


@pytest.fixture(scope="module")
def prepared(fixture_dir, tmp_path_factory: pytest.TempPathFactory) -> PreparedDataset:
    result = prepare(NAME, source=fixture_dir[0], workdir=tmp_path_factory.mktemp("work"), progress=False)
    assert result.status == "prepared"
    return PreparedDataset(result.path)


def hand_ke1(row: pd.Series) -> float:
    """Ke1 of one row, written out: U_i = I_i·R_a·sign(ω_i) + C_e·ω_i, Σ|U_i||I_i| / (I_nl·Σ|U_i|)."""
    power, weight = 0.0, 0.0
    for i in (1, 2, 3):
        current, speed = row[f"m{i}cur"], row[f"m{i}vel"]
        sign = int(speed > 0) - int(speed < 0)
        voltage = current * R_A * sign + C_E * speed
        power += abs(voltage) * abs(current)
        weight += abs(voltage)
    return power / (I_NL * weight)


def test_definition_matches_the_paper_configs() -> None:
    assert DEFINITION.classes == ("gray", "green", "red", "table")
    assert isinstance(get_loader(DEFINITION), BelyaevKushnarevLoader)
    assert set(DEFINITION.views) == {"main", "trajectories"}
    cur, vel = ["m1cur", "m2cur", "m3cur"], ["m1vel", "m2vel", "m3vel"]
    expected = {
        "set_1": [*cur, *vel],
        "set_2": [*cur, *vel, "Ke1"],
        "set_3": ["movedir", "Ke1"],
        "set_4_extra": ["movedir", "m1pow", "m2pow", "m3pow"],
    }
    for name, columns in expected.items():
        assert list(DEFINITION.feature_set(name).columns) == columns
        kalman = [c if c == "movedir" else f"{c}_corr" for c in columns]
        assert list(DEFINITION.feature_set(f"kalman_{name}").columns) == kalman
    assert {f.view for f in DEFINITION.feature_sets.values()} == {"main"}
    assert DEFINITION.constant("back_emf_constant") == C_E
    assert DEFINITION.constant("armature_resistance") == R_A
    assert DEFINITION.constant("no_load_current") == I_NL
    assert len(motor_models(DEFINITION)) == 3


def test_prepared_views_runs_and_columns(prepared: PreparedDataset, fixture_dir) -> None:
    tables = fixture_dir[1]
    main = prepared.view("main")
    assert prepared.classes == list(SURFACES)
    expected_runs = sum(table["exp_idx"].nunique() for stem, table in tables.items() if stem in SURFACES)
    assert len(main.run_ids) == expected_runs == 24
    assert len(main.frame) == sum(len(tables[s]) for s in SURFACES)
    assert [prepared.classes[c] for c in np.unique(main.run_labels())] == list(SURFACES)
    for feature_set in DEFINITION.feature_sets.values():
        view, spec = prepared.feature_view(feature_set.name)
        assert view.array(spec.columns).shape == (len(view.frame), len(spec.columns))
    runs = prepared.manifest["runs"]
    assert runs[0]["name"] == "gray/000" and runs[0]["files"] == {"csv": "gray.csv"}
    for start, stop in main.run_bounds:
        time = main.frame["time"].to_numpy()[start:stop]
        np.testing.assert_allclose(time, (np.arange(stop - start) / 30.0).astype(np.float32))
    again = prepare(NAME, source=fixture_dir[0], workdir=prepared.path.parent.parent, progress=False)
    assert again.status == "up-to-date"


def test_trajectories_kept_apart_and_undefined_rows_dropped(prepared: PreparedDataset, fixture_dir) -> None:
    main, trajectories = prepared.view("main"), prepared.view("trajectories")
    assert set(main.run_ids).isdisjoint(trajectories.run_ids)
    names = [prepared.run_name(r) for r in trajectories.run_ids]
    assert names == [
        f"{kind}/{k:03d}-{s}" for kind in ("circle", "square") for k, s in enumerate(("gray", "green", "table", "red"))
    ]
    defined = {kind: fixture_dir[1][kind]["surf"] != "undefined" for kind in ("circle", "square")}
    assert len(trajectories.frame) == sum(int(d.sum()) for d in defined.values())
    assert all(0 < d.sum() < len(d) for d in defined.values())
    label_of_run = dict(
        zip(trajectories.run_ids, (prepared.classes[c] for c in trajectories.run_labels()), strict=True)
    )
    assert all(name.endswith(label_of_run[r]) for name, r in zip(names, trajectories.run_ids, strict=True))
    assert trajectories.channels == main.channels


def test_ke1_equals_hand_computation(prepared: PreparedDataset, fixture_dir) -> None:
    gray = fixture_dir[1]["gray"]
    moving = gray.index[(gray[["m1vel", "m2vel", "m3vel"]] != 0).all(axis=1)][:3]
    one_wheel_still = gray.index[(gray["m1vel"] == 0) & (gray["m2vel"] != 0)][:2]
    rows = [*moving, *one_wheel_still]
    assert len(rows) == 5
    derived = derive_energy_features(gray.drop(columns="surf"), DEFINITION)
    view = prepared.view("main").frame
    for row in rows:
        expected = hand_ke1(gray.loc[row])
        assert derived.loc[row, "Ke1"] == pytest.approx(expected, rel=1e-12)
        assert view.loc[row, "Ke1"] == pytest.approx(expected, rel=1e-6)  # gray is the first run block
        for i in (1, 2, 3):
            current, speed = gray.loc[row, f"m{i}cur"], gray.loc[row, f"m{i}vel"]
            voltage = current * R_A * np.sign(speed) + C_E * speed
            assert derived.loc[row, f"m{i}vol"] == pytest.approx(voltage, rel=1e-12)
            assert derived.loc[row, f"m{i}pow"] == pytest.approx(abs(voltage) * current, rel=1e-12)


def test_zero_speed_rows(fixture_dir) -> None:
    gray = fixture_dir[1]["gray"]
    at_rest = (gray[["m1vel", "m2vel", "m3vel"]] == 0).all(axis=1).to_numpy()
    assert at_rest.sum() >= 3 * 6  # three rows at the start of every run
    derived = derive_energy_features(gray.drop(columns="surf"), DEFINITION)
    currents = gray.loc[at_rest, ["m1cur", "m2cur", "m3cur"]].to_numpy()
    np.testing.assert_allclose(derived.loc[at_rest, "Ke1"], currents.mean(axis=1) / I_NL, rtol=1e-12)
    for i in (1, 2, 3):
        assert (derived.loc[at_rest, f"m{i}vol"] == 0).all()
        assert (derived.loc[at_rest, f"m{i}pow"] == 0).all()
    assert np.isfinite(derived.to_numpy()).all()


def whole_file_filter(table: pd.DataFrame) -> dict[str, np.ndarray]:
    """m{i}cur_corr and m{i}vel_corr from the filter run over every row of a source table."""
    out = {}
    for i, model in zip((1, 2, 3), motor_models(DEFINITION), strict=True):
        current, speed = kalman_filter(model, table[f"m{i}setvel"], table[f"m{i}cur"], table[f"m{i}vel"])
        out[f"m{i}cur_corr"], out[f"m{i}vel_corr"] = current, speed
    return out


def test_kalman_runs_over_the_whole_file(prepared: PreparedDataset, fixture_dir) -> None:
    """The filter sees every row of a file, the dropped `undefined` rows included, before the cut into runs."""
    tables = fixture_dir[1]
    main = prepared.view("main").frame
    expected = whole_file_filter(tables["gray"])
    gray = main[main["run"] < 6]
    assert len(gray) == len(tables["gray"])
    for column, values in expected.items():
        np.testing.assert_allclose(gray[column], values, rtol=1e-6, atol=1e-4)
    square = tables["square"]
    defined = (square["surf"] != "undefined").to_numpy()
    runs = prepared.view("trajectories")
    in_square = [r for r in runs.run_ids if prepared.run_name(r).startswith("square/")]
    rows = runs.frame[runs.frame["run"].isin(in_square)]
    expected = whole_file_filter(square)
    for column, values in expected.items():
        np.testing.assert_allclose(rows[column], values[defined], rtol=1e-6, atol=1e-4)
    # square's green block starts 8 rows after the setpoint change at row 70: a per-run filter would differ
    start = int(np.flatnonzero(defined & (square["surf"] == "green").to_numpy())[0])
    assert start == 78 and square["m2setvel"].iloc[70] == square["m2setvel"].iloc[start] != 0
    restarted = whole_file_filter(square.iloc[start:])
    assert restarted["m2vel_corr"][0] != pytest.approx(expected["m2vel_corr"][start], abs=1e-3)


def test_runs_derived_without_exp_idx_and_speedamp(tmp_path: Path, prepared: PreparedDataset) -> None:
    write_bk_fixture(tmp_path / "source", exp_idx=False, speedamp=False, ramp_rows=0)
    runs = BelyaevKushnarevLoader().discover(DEFINITION, tmp_path / "source")
    main = [r for r in runs if r.view == "main"]
    assert [r.name for r in main[:3]] == ["gray/000", "gray/001", "gray/002"]
    assert len(main) == 24 and len([r for r in runs if r.view == "trajectories"]) == 8
    frame = BelyaevKushnarevLoader().load_run(DEFINITION, main[1], {})["main"]
    assert frame["speedamp"].to_numpy() == pytest.approx(0.3 * SPEED_SCALE, rel=1e-6)


def with_time_column(folder: Path, step: float = 0.04) -> pd.DataFrame:
    """Add a last `time` column to gray.csv that restarts at 5 s in every experiment."""
    gray = pd.read_csv(folder / "gray.csv")
    gray["time"] = 5.0 + gray.groupby("exp_idx").cumcount() * step
    gray.to_csv(folder / "gray.csv", index=False)
    return gray


def test_time_column_is_used_when_present(tmp_path: Path) -> None:
    write_bk_fixture(tmp_path, directions=(0,), speeds=(0.1, 0.3))
    gray = with_time_column(tmp_path)
    loader = BelyaevKushnarevLoader()
    runs = [r for r in loader.discover(DEFINITION, tmp_path) if r.name.startswith("gray/")]
    assert len(runs) == 2
    for run, (_, rows) in zip(runs, gray.groupby("exp_idx"), strict=True):
        frame = loader.load_run(DEFINITION, run, {})["main"]
        assert frame.columns[0] == "time" and "time" not in frame.columns[1:]
        np.testing.assert_allclose(frame["time"], np.arange(len(rows)) * 0.04, atol=1e-9)


def test_load_order_does_not_change_results(fixture_dir) -> None:
    loader = BelyaevKushnarevLoader()
    runs = loader.discover(DEFINITION, fixture_dir[0])
    forward = [loader.load_run(DEFINITION, r, {}) for r in runs]
    backward = [loader.load_run(DEFINITION, r, {}) for r in reversed(runs)][::-1]
    for a, b in zip(forward, backward, strict=True):
        pd.testing.assert_frame_equal(next(iter(a.values())), next(iter(b.values())))


def edit(column: str, row: int, value: object, stem: str = "gray"):
    def apply(folder: Path) -> None:
        table = pd.read_csv(folder / f"{stem}.csv")
        table[column] = table[column].astype(object)
        table.loc[row, column] = value
        table.to_csv(folder / f"{stem}.csv", index=False)

    return apply


def drop_column(column: str, stem: str = "gray"):
    def apply(folder: Path) -> None:
        pd.read_csv(folder / f"{stem}.csv").drop(columns=column).to_csv(folder / f"{stem}.csv", index=False)

    return apply


def rename_file(old: str, new: str | None):
    def apply(folder: Path) -> None:
        if new is None:
            (folder / old).unlink()
        else:
            (folder / old).rename(folder / new)

    return apply


def repeat_time(folder: Path) -> None:
    """A given time column that repeats a timestamp inside the second experiment."""
    gray = with_time_column(folder)
    second = gray.index[gray["exp_idx"] == gray["exp_idx"].iloc[-1]]
    gray.loc[second[4], "time"] = gray.loc[second[3], "time"]
    gray.to_csv(folder / "gray.csv", index=False)


def move_block(folder: Path) -> None:
    """The last rows of the file return to the first experiment's exp_idx."""
    table = pd.read_csv(folder / "gray.csv")
    table.loc[table.index[-5:], "exp_idx"] = table["exp_idx"].iloc[0]
    table.to_csv(folder / "gray.csv", index=False)


BAD_INPUTS = {
    "missing column": (drop_column("m2vel"), r"gray\.csv, run 'gray', column 'm2vel': missing column\(s\) 'm2vel'"),
    "empty cell": (edit("m1cur", 7, np.nan), r"gray\.csv, run 'gray', column 'm1cur', row 7: contains NaN"),
    "text in numbers": (edit("m3vel", 4, "fast"), r"column 'm3vel', row 4: non-numeric value 'fast'"),
    "negative current": (edit("m1cur", 5, -0.2), r"column 'm1cur', row 5: negative current"),
    "movedir off grid": (edit("movedir", 9, 47.0), r"column 'movedir', row 9: movedir 47.0 is not a multiple of 5"),
    "movedir out of range": (edit("movedir", 0, 360.0), r"column 'movedir', row 0: movedir 360.0"),
    "fractional exp_idx": (edit("exp_idx", 3, 0.5), r"column 'exp_idx', row 3: exp_idx 0.5 is not an integer"),
    "time not increasing": (repeat_time, r"run 'gray/001', column 'time', row \d+: time does not increase"),
    "split experiment": (move_block, r"column 'exp_idx', row \d+: exp_idx 0 appears again"),
    "wrong surf": (
        edit("surf", 2, "green"),
        r"column 'surf', row 2: surf 'green' differs from the file's surface 'gray'",
    ),
    "unknown wheel surface": (
        edit("w2surf", 11, "carpet", "circle"),
        r"circle\.csv.*column 'w2surf', row 11: unknown surface 'carpet'",
    ),
    "missing wheel surface": (drop_column("w3surf", "square"), r"square\.csv.*column 'w3surf': missing column"),
    "unknown surface file": (rename_file("red.csv", "brown.csv"), r"brown\.csv: unknown surface file 'brown\.csv'"),
    "missing surface file": (rename_file("table.csv", None), r"table\.csv: file is missing"),
    "missing trajectory file": (rename_file("circle.csv", None), r"circle\.csv: file is missing"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_is_reported(tmp_path: Path, case: str) -> None:
    break_input, message = BAD_INPUTS[case]
    write_bk_fixture(tmp_path / "source", directions=(0, 90), speeds=(0.1,))
    break_input(tmp_path / "source")
    with pytest.raises(DataError, match=message):
        prepare(NAME, source=tmp_path / "source", workdir=tmp_path / "work", progress=False)
    assert not (tmp_path / "work" / "prepared" / NAME).exists()
