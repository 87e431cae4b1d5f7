"""vmc.distributed on a LocalCluster of two worker processes equals vmc.solve_many."""

import numpy as np
import pytest

import vmc

distributed = pytest.importorskip("distributed")
import vmc.distributed  # noqa: E402


def test_dask_local_cluster_equals_solve_many():
    problems = [vmc.scenarios.random_field(seed, obstacles=3) for seed in range(8)]
    problems.append(vmc.scenarios.breakwell(0.1))
    method = vmc.Bvmc(reference=vmc.scenarios.ROBOT_BVMC_REFERENCE)
    nodes = [10] * 8 + [1]  # the last item fails: too few nodes
    local = vmc.solve_many(problems, method, nodes)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  host="127.0.0.1") as cluster, distributed.Client(cluster) as client:
        remote = vmc.distributed.solve_many(problems, method, nodes, client=client, chunk_size=3)
    assert len(remote) == len(local)
    for a, b in zip(local[:-1], remote[:-1]):
        assert isinstance(b, vmc.Solution)
        assert a.status == b.status and a.cost == b.cost and a.stats["iterations"] == b.stats["iterations"]
        np.testing.assert_array_equal(a.states, b.states)
        assert b.problem.to_dict() == a.problem.to_dict()
    assert isinstance(remote[-1], vmc.InvalidInputError) and str(remote[-1]) == str(local[-1])
    # the attributes cross the process boundary with the exception
    assert local[-1].field == "nodes" and local[-1].got == 1
    assert (remote[-1].field, remote[-1].expected, remote[-1].got) == (local[-1].field, local[-1].expected, 1)
