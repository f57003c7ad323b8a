"""The report's drawing helpers (:mod:`singscan.report.drawers`): forked before the
work they draw, they give each job's result in order, survive a failed warm-up,
pass a job's exception on, and are gone after ``close``."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from singscan.engines.workers import start_method
from singscan.model.loading import load_robot
from singscan.report.drawers import Drawers

pytestmark = pytest.mark.skipif(start_method() != "fork", reason="helpers need fork")


def _joints(robot, k):
    return (robot.n, robot.joints[k % robot.n], k * k)


def _fails(robot, k):
    raise ValueError(f"job {k} of {robot.n} joints")


def test_jobs_in_order_in_the_helpers():
    robot = load_robot("planar_3r")
    with Drawers(robot, 2) as helpers:
        got = helpers.map(_joints, list(range(9)))
    assert got == [_joints(robot, k) for k in range(9)]


def test_one_process_when_asked_for_one():
    robot = load_robot("planar_2r")
    d = Drawers(robot, 1).start()
    assert d.map(_joints, [0, 1, 2]) == [_joints(robot, k) for k in range(3)]
    d.close()


def test_a_failing_job_raises_here_and_the_helpers_stop():
    robot = load_robot("planar_2r")
    d = Drawers(robot, 2).start()
    pool = d._helpers
    processes = list(pool._pool)
    with pytest.raises(ValueError, match="job 1 of 2 joints"):
        d.map(_fails, [1, 2, 3])
    d.close()
    assert all(not p.is_alive() for p in processes)


def test_a_failed_warm_up_does_not_hang_the_pool():
    # multiprocessing restarts a helper whose initializer raises, for ever: the
    # warm-up (importing matplotlib) must not raise.  Run apart, with a timeout.
    code = textwrap.dedent(
        """
        import singscan.report.drawers as dr
        from singscan.model.loading import load_robot

        def broken():
            raise RuntimeError("no fonts here")

        dr._warm = broken

        def job(robot, k):
            return k + robot.n

        robot = load_robot("planar_2r")
        with dr.Drawers(robot, 2) as helpers:
            print(helpers.map(job, [1, 2, 3]))
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[3, 4, 5]"


def test_views_need_the_helpers_of_their_robot():
    import singscan.report.html as html_report

    with Drawers(load_robot("planar_2r"), 1) as helpers:
        with pytest.raises(ValueError, match="helpers"):
            html_report.family_views(load_robot("planar_3r"), {"families": []}, helpers=helpers)
