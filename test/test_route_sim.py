"""The route follower in the whole stack (one short run): `omnicrawler run --scenario bend_90
--route config/routes/bend_90.yaml` at 240 Hz physics, 120 Hz control, no operator input. The
pipe_network routes are bench/route_follower.py's (minutes each)."""

import pytest

from crawler_bringup.plan import RunOptions
from crawler_bringup.run import execute
from crawler_model.route import load_route

pytestmark = pytest.mark.ros


def test_bend_90_route_climbs_stops_rolls_traverses_and_stops_at_the_end():
    route = load_route("bend_90")
    opts = RunOptions("bend_90", duration_s=40.0, physics_hz=240.0, rate_hz=120.0, route=route)
    r = execute(opts).report
    assert r["route"]["completed"], r
    assert r["route"]["segments_done"] == 3
    assert r["route"]["end_error_m"] < 0.05, r  # ground truth: the distance along the pipe
    assert r["sim_time_s"] < 39.0  # the run ended when the route was done
    assert not r["fell"] and r["lockstep_stalls"] == 0
    assert not [f for f in r["faults"] if f.startswith("ERROR")], r
    assert r["climbed_m"] == pytest.approx(route.length_m, abs=0.05)
    # in the bent chain the drives run their own walls (inner and outer ±19 % apart) and the
    # clamping is not lowered: 4.2 mm here (54 mm with the tracks held equal); docs/control.md
    # "Through a bend"
    assert r["max_slip_m"] < 0.01, r
