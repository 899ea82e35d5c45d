"""Two worker processes on one PostgreSQL study: every trial lands in it, none is lost or repeated.

Runs against the server of $SURFCLASS_TEST_POSTGRES (.ci/postgres.sh starts one)."""

import json

import optuna

from surfclass.splits import SplitConfig
from surfclass.tuning import TuneConfig, tune
from surfclass.tuning.tuner import FINISHED, create_study

SPLIT = SplitConfig(chunk_seconds=5.0)


def test_two_workers_share_one_postgres_study(workdir, postgres_url):
    config = TuneConfig.from_options(
        dataset="borealtc", model="cnn", features="set_2", split=SPLIT, trials=4, epochs=3, threads=1
    )
    result = tune(config, workdir=workdir, storage=postgres_url, jobs=2)
    assert optuna.get_all_study_names(postgres_url) == [config.study_name]
    trials = create_study(config, postgres_url).get_trials(deepcopy=False)
    finished = [t for t in trials if t.state in FINISHED]
    assert len(finished) == config.trials == result.completed + result.pruned
    assert sorted(t.number for t in trials) == list(range(len(trials)))
    assert all(t.state in FINISHED or t.user_attrs.get("surplus") for t in trials)
    points = [json.dumps(t.params, sort_keys=True) for t in finished]
    assert len(set(points)) == len(points)
    assert len({t.user_attrs["worker"] for t in finished}) == 2
