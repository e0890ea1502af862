"""map_arm on a Dask cluster gives the same map as in-process for the same seed."""

import pytest

import pnskit
from pnskit.singularity.mapper import map_arm


def _strip(d):
    d = dict(d)
    d["meta"] = {k: v for k, v in d["meta"].items() if k != "time_s"}
    return d


def test_dask_map_equals_in_process_map():
    distributed = pytest.importorskip("distributed")
    arm = pnskit.load_robot("ur5")
    ref = map_arm(arm, starts=40, seed=3, max_rounds=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            m = map_arm(arm, starts=40, seed=3, max_rounds=2, progress=False, scheduler=client)
    assert _strip(m.to_dict()) == _strip(ref.to_dict())
    with pytest.raises(ValueError, match="robot="):
        map_arm(pnskit.Arm.from_model(arm.model), starts=10, scheduler="tcp://127.0.0.1:1", progress=False)
