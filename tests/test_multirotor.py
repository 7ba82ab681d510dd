"""Any multirotor: rotors from geometry, N per-rotor keys, the constrained allocator, controllability
(ACAI) after rotor losses, and hexa- and octocopters flown through lost rotors."""

import itertools
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from vtolftc import ConfigError, load_scenario, simulate
from vtolftc.base import records as L
from vtolftc.cli import main
from vtolftc.model import actuators as A
from vtolftc.model import airframe
from vtolftc.sim.packing import pack_vehicle
from vtolftc.studies import controllability as C


def _vehicle(layout, spin="", arm=0.275, anti=0.1, mass=1.535, g=9.8, positions=(), axes=()):
    return SimpleNamespace(layout=layout, spin=spin, arm=arm, anti_torque=anti, mass=mass, gravity=g,
                           rotor_positions=positions, rotor_axes=axes)  # fmt: skip


# ---- geometry -------------------------------------------------------------------------------------


@pytest.mark.parametrize("layout", ["plus", "x"])
def test_the_quadrotors_effectiveness_is_the_mixer_12_to_the_last_bit(layout):
    v = _vehicle(layout, arm=0.225, anti=0.0383)
    B = airframe.effectiveness(v)
    col = np.empty(4)
    for j in range(4):
        f = np.zeros(4)
        f[j] = 1.0
        A.mix(f, v.arm, v.anti_torque, col, layout == "x")
        assert np.array_equal(B[:, j], col)  # the closed form and the geometry: one matrix


def test_ring_layouts_number_counter_clockwise_from_the_nose_and_alternate_spin():
    hx = _vehicle("hex-x", arm=1.0)
    r = airframe.positions(hx)
    angles = np.degrees(np.arctan2(r[:, 1], r[:, 0])) % 360
    assert_allclose(angles, [30, 90, 150, 210, 270, 330], atol=1e-12)
    assert list(airframe.spins(hx)) == [1, -1, 1, -1, 1, -1]
    ox = _vehicle("octo-plus", arm=1.0, spin="PPNNPPNN")
    assert_allclose(np.degrees(np.arctan2(*airframe.positions(ox)[1, 1::-1])), 45.0)
    assert list(airframe.spins(ox)) == [1, 1, -1, -1, 1, 1, -1, -1]
    B = airframe.effectiveness(hx)
    # rotor 2 at +90 deg (on the +y arm): no pitch, roll +D per newton, yaw -C (spin N)
    assert_allclose(B[:, 1], [1.0, 1.0, 0.0, -0.1], atol=1e-15)


def test_a_tilted_rotor_puts_its_thrust_and_its_lever_on_the_right_rows():
    pos = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    tilt = math.radians(10)
    axes = [[0.0, math.sin(tilt), math.cos(tilt)], [0, 0, 1], [0, 0, 1], [0, 0, 1]]
    v = _vehicle("custom", spin="PNPN", anti=0.05, positions=pos, axes=axes)
    B = airframe.effectiveness(v)
    n0 = np.array(axes[0])
    expect = np.concatenate([[n0[2]], np.cross(pos[0], n0) + 0.05 * n0])
    assert_allclose(B[:, 0], expect, atol=1e-15)
    assert_allclose(airframe.lateral_force_at_hover(v)[1], 1.535 * 9.8 / (3 + math.cos(tilt)) * math.sin(tilt))



def _cant(preset, deg, spec=()):
    """Each rotor of ``preset`` (with ``spec``) tilted by ``deg`` about its arm, towards its own drag torque
    (a yaw cant)."""
    v = load_scenario(preset, list(spec)).vehicle
    r, s, d = airframe.positions(v), airframe.spins(v), math.radians(deg)
    axes = []
    for j in range(v.n_rotors):
        a = math.atan2(r[j, 1], r[j, 0])
        axes.append([-s[j] * math.sin(d) * math.sin(a), s[j] * math.sin(d) * math.cos(a), math.cos(d)])
    return ["vehicle.rotor_axes=" + json.dumps(axes)]


def test_tilted_rotors_push_the_body_along_their_axes_where_the_rotor_stage_makes_the_thrusts(rng):
    from vtolftc.model.dynamics import plant_derivative
    from vtolftc.model.rotation import quat_rotation_of

    scn = load_scenario("hexa-fault", _cant("hexa-fault", 10.0))
    veh = pack_vehicle(scn.vehicle, scn.actuators)
    nv = airframe.axes(scn.vehicle)
    m, g = scn.vehicle.mass, scn.vehicle.gravity
    for _ in range(20):  # (5) with R [f_x, f_y, T]: the force sum_j f_j n_j, rotated, by hand
        x = np.zeros(L.N_X)
        q = rng.normal(size=4)
        x[L.X_Q : L.X_Q + 4] = q / np.linalg.norm(q)
        f = np.zeros(L.MAX_ROTORS)
        f[:6] = rng.uniform(0.0, 6.0, 6)
        d_f = rng.normal(size=3)
        out = np.empty(L.N_X)
        plant_derivative(x, f[:6] @ nv[:, 2], np.zeros(3), f, d_f, np.zeros(3), veh, np.empty((3, 3)), out)
        want = (quat_rotation_of(x[L.X_Q : L.X_Q + 4]) @ (nv.T @ f[:6]) + d_f) / m - [0.0, 0.0, g]
        assert_allclose(out[L.X_V : L.X_V + 3], want, rtol=1e-12, atol=1e-12)
    upright = pack_vehicle(load_scenario("hexa-fault").vehicle, scn.actuators)
    assert upright[L.VEH_LATERAL_ON] == 0.0 and veh[L.VEH_LATERAL_ON] == 1.0


def test_a_canted_octocopter_that_loses_a_rotor_is_pushed_sideways_and_the_robust_law_holds_it():
    # octo-x PNPNPNPN with a 10 deg yaw cant: the pushes cancel at hover (equal thrusts), not once rotor 1 is lost
    spec = ["faults.rotor_mode=['lost', 'ok', 'ok', 'ok', 'ok', 'ok', 'ok', 'ok']"]
    canted = load_scenario("octo-fault", [*spec, *_cant("octo-fault", 10.0, spec)])
    assert_allclose(airframe.lateral_force_at_hover(canted.vehicle), 0.0, atol=1e-12)
    upright = load_scenario("octo-fault", spec)
    assert simulate(upright, "se3").metrics()["pos_err_rms_settled"] < 1e-3
    assert simulate(canted, "se3").metrics()["pos_err_rms_settled"] > 0.02  # no integral action: held off by the push
    rftc = simulate(canted, "rftc").metrics()
    assert rftc["status"] == "completed" and rftc["pos_err_rms_settled"] < 0.01


def test_tilted_rotors_without_a_rotor_stage_are_warned_of():
    tilted = "vehicle.rotor_axes=" + json.dumps([[0.1, 0.0, 1.0]] * 6)
    ideal = load_scenario("hexa-fault", [tilted, "actuators.model='ideal'"]).warnings()
    assert any("rotor_axes" in w and "actuators.model = 'rotors'" in w for w in ideal)
    assert not any("rotor_axes" in w for w in load_scenario("hexa-fault", [tilted]).warnings())
    upright = "vehicle.rotor_axes=" + json.dumps([[0.0, 0.0, 1.0]] * 6)  # axes given, none tilted
    assert not any("rotor_axes" in w for w in load_scenario("hexa-fault", [upright, "actuators.model='ideal'"]).warnings())
    # the warning, the packed flag and check's line ask one question (airframe.tilted) of the same axes
    for axes, leans in ((tilted, True), (upright, False)):
        scn = load_scenario("hexa-fault", [axes])
        assert airframe.tilted(scn.vehicle) is leans
        assert pack_vehicle(scn.vehicle, scn.actuators)[L.VEH_LATERAL_ON] == float(leans)
        said = [line for line in C.lines(scn, C.of_scenario(scn)) if "tilted rotors" in line]
        assert said == (["  tilted rotors: a body-x/y force of [1.962, 0] N at hover (equal thrusts); the plant applies "
                         "it, the laws meet it as a disturbance"] if leans else [])  # fmt: skip

# ---- per-rotor keys -------------------------------------------------------------------------------


def test_per_rotor_keys_take_the_vehicles_n_and_a_wrong_length_names_it():
    s = load_scenario("hexa-fault")
    assert s.vehicle.n_rotors == 6
    assert len(s.faults.rotor_eps) == len(s.faults.rotor_bias) == len(s.faults.rotor_stuck_value) == 6
    assert load_scenario("octo-fault").faults.rotor_mode[:3] == ("lost", "lost", "ok")
    with pytest.raises(ConfigError, match=r"faults.rotor_mode.*a list of 6 entries.*the vehicle has 6"):
        load_scenario("hexa-fault", ["faults.rotor_mode=['ok','lost','ok','ok']"])
    with pytest.raises(ConfigError, match=r"faults.rotor_eps.*a list of 4 entries"):
        load_scenario("airframe-fault", ["faults.rotor_eps=[0,0,0,0,0,0.2]"])
    with pytest.raises(ConfigError, match="vehicle.spin"):
        load_scenario("hexa-fault", ["vehicle.spin='PPNN'"])


def test_a_wrong_length_is_one_line_and_exit_2(capsys):
    assert main(["check", "hexa-fault", "--set", "faults.rotor_bias=[0,0,0,0]"]) == 2
    err = capsys.readouterr().err
    assert "a list of 6 entries" in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_an_airframe_that_cannot_hold_yaw_with_every_rotor_in_is_warned_of_before_it_flies():
    # six rotors spinning one way: their drag torque at hover has nothing to cancel it (check: ACAI -0.31 N m)
    said = load_scenario("hexa-fault", ["vehicle.spin='PPPPPP'"]).warnings()
    assert [w for w in said if "cannot hold yaw" in w] == [
        "with every rotor in, the airframe cannot hold yaw: at hover its rotors (spin PPPPPP) leave a yaw torque of "
        "0.314 N m that no thrusts cancel, so it turns or spins up from the start; `vtolftc check` prints its "
        "controllability"
    ]
    # 6 x C m g / 6 = 0.016 m x 19.62 N: the drag torque of six equal thrusts, by hand
    assert airframe.yaw_room_at_hover(load_scenario("hexa-fault", ["vehicle.spin='PPPPPP'"]).vehicle, 0.0, 6.54) == \
        pytest.approx(-0.016 * 2.0 * 9.81)  # fmt: skip
    for spin in ("PNPNPN", "PPNNPN"):  # the standard pattern and Du et al.'s: yaw held with every rotor in
        assert not any("cannot hold yaw" in w for w in load_scenario("hexa-fault", [f"vehicle.spin='{spin}'"]).warnings())


def test_another_rotor_count_drops_the_bases_empty_rotor_lists_and_names_one_that_holds_a_fault(tmp_path):
    # hexa-fault's rotor_eps, rotor_bias and rotor_stuck_value are six zeros: they said nothing, and a file that
    # made it an octocopter was refused for a list it never wrote
    octo = tmp_path / "octo.toml"
    octo.write_text('base = "hexa-fault"\n[vehicle]\nlayout = "octo-x"\n[faults]\nrotor_mode = []\n')
    s = load_scenario(octo)
    assert s.vehicle.n_rotors == 8 and s.vehicle.spin == ""  # PPNNPN was the hexacopter's: the layout's own
    assert s.faults.rotor_eps == s.faults.rotor_bias == s.faults.rotor_stuck_value == (0.0,) * 8
    assert s.faults.rotor_mode == ("ok",) * 8
    same = load_scenario("hexa-fault", ["vehicle.layout='octo-x'", "faults.rotor_mode=[]"])  # the same by --set
    assert (same.faults, same.vehicle.spin) == (s.faults, "")
    # a list that holds a fault cannot be read for other rotors: named, with where it came from
    octo.write_text('base = "hexa-fault"\n[vehicle]\nlayout = "octo-x"\n')
    with pytest.raises(ConfigError, match=r"faults.rotor_mode = .*'lost'.*these are hexa-fault's, for its 6 rotors"):
        load_scenario(octo)
    with pytest.raises(ConfigError, match=r"faults.rotor_eps = \[0.3, .*airframe-fault's, for its 4 rotors"):
        load_scenario("airframe-fault", ["vehicle.layout='hex-x'"])
    # a list the file (or a --set) writes itself keeps its length, and a wrong one is refused as ever
    with pytest.raises(ConfigError, match=r"faults.rotor_eps.*a list of 8 entries"):
        load_scenario("hexa-fault", ["vehicle.layout='octo-x'", "faults.rotor_mode=[]", "faults.rotor_eps=[0,0,0,0,0,0]"])
    with pytest.raises(ConfigError, match="vehicle.spin"):
        load_scenario("hexa-fault", ["vehicle.layout='octo-x'", "faults.rotor_mode=[]", "vehicle.spin='PPNNPN'"])
    assert load_scenario("hexa-fault", ["vehicle.spin='PNPNPN'"]).vehicle.spin == "PNPNPN"  # the same count: as set


# ---- the allocator --------------------------------------------------------------------------------


def _matrix(scn_name, sets=()):
    s = load_scenario(scn_name, list(sets))
    return s, pack_vehicle(s.vehicle, s.actuators), airframe.effectiveness(s.vehicle)


def _alloc(veh, T, tau, fixed=None):
    f, un, work = np.zeros(L.MAX_ROTORS), np.zeros(4), np.zeros(A.ALLOC_WORK)
    fx = np.full(L.MAX_ROTORS, np.nan) if fixed is None else fixed
    cut = A.allocate_matrix(T, np.asarray(tau, float), veh, fx, veh[L.VEH_F_MIN], veh[L.VEH_F_MAX], f, un, work)
    return f, un, cut


def test_the_general_allocator_gives_the_closed_forms_thrusts_on_a_quad_where_the_wrench_fits():
    s, veh, B = _matrix("airframe-fault")
    assert veh[L.VEH_LAYOUT] == A.LAYOUT_X
    mg = s.vehicle.mass * s.vehicle.gravity
    rng = np.random.default_rng(3)
    compared = 0
    for _ in range(300):
        T, tau = mg * rng.uniform(0.3, 1.5), rng.normal(size=3) * [0.3, 0.3, 0.02]
        closed, un_c, w = np.zeros(4), np.zeros(4), np.zeros(4)
        cut_c = A.allocate(T, tau, veh[L.VEH_ARM], veh[L.VEH_ANTI_TORQUE], veh[L.VEH_F_MIN], veh[L.VEH_F_MAX],
                           closed, un_c, w, True)  # fmt: skip
        f, un, cut = _alloc(veh, T, tau)
        if not cut_c:
            compared += 1
            assert not cut
            assert_allclose(f[:4], closed, rtol=0, atol=1e-12 * mg)
    assert compared > 100


def test_the_allocator_keeps_every_rotor_within_its_limits_and_makes_a_wrench_that_fits_exactly():
    s, veh, B = _matrix("hexa-fault")
    f_min, f_max = veh[L.VEH_F_MIN], veh[L.VEH_F_MAX]
    mg = s.vehicle.mass * s.vehicle.gravity
    rng = np.random.default_rng(7)
    exact = 0
    for _ in range(400):
        T, tau = mg * rng.uniform(0.0, 2.0), rng.normal(size=3) * [0.8, 0.8, 0.08]
        lost = rng.integers(-1, 6)
        fixed = np.full(L.MAX_ROTORS, np.nan)
        if lost >= 0:
            fixed[lost] = 0.0
        f, un, cut = _alloc(veh, T, tau, fixed)
        assert np.all(f[:6] >= f_min) and np.all(f[:6] <= f_max)
        if lost >= 0:
            assert f[lost] == 0.0  # a rotor out of the allocation stays where it is
        made = B @ f[:6]
        assert_allclose(made, [T, *tau] - un, atol=1e-9)  # unallocated is what was not made
        if not cut:
            exact += 1
            assert_allclose(made, [T, *tau], atol=1e-9 * mg)
    assert exact > 50


def test_a_saturated_wrench_is_the_weighted_least_squares_optimum_within_the_limits():
    from scipy.optimize import lsq_linear

    s, veh, B = _matrix("hexa-fault")
    f_min, f_max = veh[L.VEH_F_MIN], veh[L.VEH_F_MAX]
    w = veh[L.VEH_ALLOC_W : L.VEH_ALLOC_W + 4] / veh[L.VEH_ALLOC_S : L.VEH_ALLOC_S + 4]
    mg = s.vehicle.mass * s.vehicle.gravity
    rng = np.random.default_rng(11)
    tried = 0
    for _ in range(200):
        T, tau = mg * rng.uniform(0.8, 1.4), rng.normal(size=3) * [2.5, 2.5, 0.3]
        fixed = np.full(L.MAX_ROTORS, np.nan)
        fixed[1] = 0.0
        f, un, cut = _alloc(veh, T, tau, fixed)
        if not cut:
            continue
        tried += 1
        keep = [0, 2, 3, 4, 5]
        v = np.array([min(T, B[0, keep].sum() * f_max), *tau])  # the thrust clipped to what the rotors make
        ref = lsq_linear(w[:, None] * B[:, keep], w * v, bounds=(f_min, f_max), tol=1e-12, method="bvls")
        ours, best = (float(np.sum((w * (B[:, keep] @ x - v)) ** 2)) for x in (f[keep], ref.x))
        # the allocator's objective adds eps ||f - f_pn||^2 / f_max^2, eps = 1e-6: it may lose that much
        assert ours <= best + 2e-6 * len(keep)
    assert tried > 20


# ---- controllability ------------------------------------------------------------------------------


def test_acai_of_a_quad_is_the_hand_computed_distance_to_its_parallelepipeds_faces():
    # B invertible: Omega = B [f_min, f_max]^4 has the faces f_j = f_min and f_j = f_max, f = B^-1 w; the
    # distance of G to the face f_j = c is |f_j(G) - c| / |row j of B^-1|
    v = _vehicle("plus", arm=0.2, anti=0.03, mass=1.0, g=9.81)
    f_min, f_max = 0.5, 6.0
    B = airframe.effectiveness(v)
    Binv = np.linalg.inv(B)
    G = np.array([9.81, 0, 0, 0])
    fG = Binv @ G  # m g / 4 each
    hand = min(min(fG[j] - f_min, f_max - fG[j]) / np.linalg.norm(Binv[j]) for j in range(4))
    assert_allclose(C.acai(B, f_min, f_max, G), hand, rtol=1e-12)
    # out of reach (a thrust-to-weight below 1): minus the distance
    assert C.acai(B, 0.0, 2.0, G) == pytest.approx(-(fG[0] - 2.0) / np.linalg.norm(Binv[0]), rel=1e-12)


def _acai_by_hull(B, f_min, f_max, g):
    """An independent ACAI: the facets of the convex hull of the zonotope's 2^n corners (qhull)."""
    from scipy.spatial import ConvexHull

    corners = np.array([B @ np.array(c) for c in itertools.product((f_min, f_max), repeat=B.shape[1])])
    hull = ConvexHull(corners)
    return float(np.min(-(hull.equations[:, :-1] @ g + hull.equations[:, -1])))


@pytest.mark.parametrize("spin", ["PNPNPN", "PPNNPN"])
def test_acai_agrees_with_the_convex_hull_of_the_attainable_wrenches(spin):
    v = _vehicle("hex-plus", spin=spin)
    B = airframe.effectiveness(v)
    G = np.array([v.mass * v.gravity, 0, 0, 0])
    assert_allclose(C.acai(B, 0.0, 6.125, G), _acai_by_hull(B, 0.0, 6.125, G), rtol=1e-9)
    keep = [0, 2, 3, 4, 5]  # rotor 2 lost
    assert_allclose(C.acai(B[:3, keep], 0.0, 6.125, G[:3]), _acai_by_hull(B[:3, keep], 0.0, 6.125, G[:3]), rtol=1e-9)


def test_du_et_als_hexacopters_pnpnpn_survives_no_single_loss_ppnnpn_survives_four():
    # Du, Quan, Yang and Cai (JGCD 2015): mass 1.535 kg, arm 0.275 m, k_mu 0.1, rotor thrust in [0, 6.125] N
    std = C.losses(_vehicle("hex-plus", spin="PNPNPN"), 0.0, 6.125, pairs=False)
    assert std[0].verdict == C.CONTROLLABLE and std[0].acai > 0
    for c in std[1:]:  # every single loss puts the hover wrench on the boundary: ACAI = 0
        assert c.acai == 0.0 and c.verdict == C.YAW_GIVEN_UP
    ft = C.losses(_vehicle("hex-plus", spin="PPNNPN"), 0.0, 6.125, pairs=False)
    ok = [c.lost[0] for c in ft[1:] if c.verdict == C.CONTROLLABLE]
    assert ok == [1, 2, 3, 4]
    assert all(c.acai < 0 and c.verdict == C.YAW_GIVEN_UP for c in ft[5:])
    # a quad that loses a rotor: at a static hover the opposite rotor must idle (the torques of the three
    # left balance only so), the hover wrench is on the boundary even without yaw (a spinning relaxed hover
    # is no static equilibrium, so this index does not see it)
    quad = C.losses(_vehicle("x", spin="PNPN", arm=0.225, anti=0.0383, mass=0.85, g=9.81), 0.0, 5.2)
    assert len(quad) == 5 and quad[0].verdict == C.CONTROLLABLE
    assert all(c.acai < 0 and c.acai_no_yaw == 0.0 and c.verdict == C.NOT_CONTROLLABLE for c in quad[1:])


def test_check_prints_every_single_and_double_loss_and_json_holds_the_numbers(capsys):
    main(["check", "hexa-fault"])
    out = capsys.readouterr().out
    assert "controllability at hover of the 6-rotor airframe" in out
    assert out.count(" lost ") == 6 + 15 and "rotor 2 lost" in out and "rotor 5 and 6 lost" in out
    main(["check", "hexa-fault", "--json"])
    doc = json.loads(capsys.readouterr().out)
    table = doc["controllability"]
    assert len(table) == 1 + 6 + 15
    two = next(c for c in table if c["lost"] == [2])
    assert two["verdict"] == C.CONTROLLABLE and two["acai"] > 0 and isinstance(two["acai_without_yaw"], float)


@pytest.mark.parametrize(
    "sets, said",
    [
        ([], "loses rotor 2: controllable; yaw can be kept"),  # PPNNPN, rotor 2: ACAI > 0
        (['faults.rotor_mode=["ok","ok","ok","ok","ok","lost"]'], "ACAI < 0, a yaw torque remains"),
        (['vehicle.spin="PNPNPN"'], "ACAI = 0, no margin for a yaw torque in one sense"),
        (['faults.rotor_mode=["lost","lost","ok","ok","ok","ok"]'], "loses rotor 1 and 2: not controllable"),
    ],
)
def test_check_says_what_follows_the_scenarios_own_loss(capsys, sets, said):
    """The row of the scenario's own lost rotors, in words that tell the three cases of docs/multirotors.md
    apart, and in --json as its numbers; a scenario that loses no rotor gets no such line or key."""
    args = [a for s in sets for a in ("--set", s)]
    main(["check", "hexa-fault", *args])
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "this scenario loses" in ln]
    assert len(lines) == 1 and said in lines[0], lines
    main(["check", "hexa-fault", *args, "--json"])
    own = json.loads(capsys.readouterr().out)["scenario_loss"]
    assert (own["acai"] > 0) == ("controllable;" in said) and (own["acai"] == 0.0) == ("ACAI = 0" in said)
    main(["check", "hexa-fault", "--set", 'faults.rotor_mode=["ok","ok","ok","ok","ok","ok"]', "--json"])
    assert "scenario_loss" not in json.loads(capsys.readouterr().out)


# ---- flights --------------------------------------------------------------------------------------


def _holds(res, n):
    m = res.metrics()
    f_max, f_min = m["rotor_f_max"], m["rotor_f_min"]
    assert res.status.label == "completed"
    assert m["pos_err_rms_settled"] < 0.05, m["pos_err_rms_settled"]
    assert m["yaw_err_final"] < 0.05
    assert len(m["rotor_cmd_max"]) == n
    assert max(m["rotor_cmd_max"]) <= f_max + 1e-12 and min(m["rotor_cmd_min"]) >= f_min - 1e-12
    cmd = res["rotor_cmd"]
    assert cmd.shape[1] == n and np.all(cmd <= f_max + 1e-12) and np.all(cmd >= f_min - 1e-12)
    return m


@pytest.mark.parametrize("preset, lost", [("hexa-fault", [2]), ("octo-fault", [1, 2])])
def test_the_sized_law_holds_position_and_yaw_through_the_presets_lost_rotors(preset, lost):
    res = simulate(load_scenario(preset), "rftc")
    m = _holds(res, res.n_rotors)
    assert m["rotor_isolation"] == "oracle" and m["rotors_isolated"] == lost
    after = res.time >= load_scenario(preset).faults.onset + 0.01
    for j in lost:  # the lost rotors are commanded nothing once out of the allocation, and produce nothing
        assert np.all(res["rotor_cmd"][after, j - 1] == 0.0) and np.all(res["rotor_thrust"][after, j - 1] == 0.0)
    assert [c for c, _ in res.columns() if c.startswith("rotor_cmd_")] == [f"rotor_cmd_{j + 1}" for j in range(res.n_rotors)]


@pytest.mark.parametrize(
    "sets",
    [
        # a heavier hex-plus PPNNPN frame no preset names, on a figure-eight, rotor 4 lost at 7 s
        ["vehicle.layout='hex-plus'", "vehicle.mass=2.6", "vehicle.inertia=[0.05,0.05,0.09]", "vehicle.arm=0.32",
         "faults.rotor_mode=['ok','ok','ok','lost','ok','ok']", "faults.onset=7", "reference.kind='figure8'",
         "reference.amplitude=[2,1]", "reference.rate=0.15", "reference.start=0", "reference.centre=[0,0]",
         "initial.position=[0,0,2]", "actuators.thrust_to_weight=2.2", "sim.t_final=30"],
        # an octo-plus of 2.5 kg, one rotor lost in hover at 5 s
        ["vehicle.layout='octo-plus'", "vehicle.spin=''", "vehicle.mass=2.5", "vehicle.inertia=[0.06,0.06,0.11]",
         "vehicle.arm=0.35", "faults.rotor_eps=[0,0,0,0,0,0,0,0]", "faults.rotor_bias=[0,0,0,0,0,0,0,0]",
         "faults.rotor_mode=['ok','ok','ok','ok','ok','lost','ok','ok']", "faults.onset=5",
         "reference.kind='hover'", "reference.position=[1,0,2]", "sim.t_final=25"],
    ],
    ids=["hex-plus-figure8", "octo-plus-hover"],
)
def test_the_sized_law_holds_multirotors_no_preset_names(sets):
    scn = load_scenario("hexa-fault", sets)
    assert "controllable" == next(c.verdict for c in C.of_scenario(scn) if len(c.lost) == 1
                                  and scn.faults.rotor_mode[c.lost[0] - 1] == "lost")  # fmt: skip
    _holds(simulate(scn, "rftc"), scn.vehicle.n_rotors)


def test_every_controller_flies_the_hex_through_its_lost_rotor():
    from vtolftc.control.registry import CONTROLLERS

    scn = load_scenario("hexa-fault", ["sim.t_final=25"])
    for name in CONTROLLERS:
        m = simulate(scn, name).metrics()
        assert m["status"] == "completed" and m["pos_err_rms_settled"] < 0.05, (name, m["pos_err_rms_settled"])


def test_a_circle_with_a_start_holds_its_first_point_then_sets_off():
    from vtolftc.model.references import reference_of
    from vtolftc.sim.packing import pack_reference

    ref = pack_reference(load_scenario("hexa-fault").reference)
    before, at = reference_of(ref, 13.9), reference_of(ref, 14.0)
    assert_allclose(before[L.RO_P : L.RO_P + 3], [0.0, 0.0, 2.0], atol=1e-15)
    assert np.all(before[L.RO_V : L.RO_V + 3] == 0.0)
    assert_allclose(at[L.RO_V : L.RO_V + 3], [0.0, 0.75, 0.0], atol=1e-15)  # r w along +y at phase 0
    later = reference_of(ref, 14.0 + math.pi / 0.25)  # half a turn on
    assert_allclose(later[L.RO_P : L.RO_P + 2], [-6.0, 0.0], atol=1e-12)


def test_the_animation_draws_six_rotors(tmp_path):
    from vtolftc.io.animate import render

    scn = load_scenario("hexa-fault", ["sim.t_final=11"])
    res = simulate(scn, "rftc")
    series = {k: res[k] for k in ("t", "p", "q", "p_r", "rotor_thrust")}
    out = render(scn, series, tmp_path / "hex.gif", max_frames=3)
    assert out.stat().st_size > 0
