"""Whole-body collisions (docs/design.md §1.11): the obstacle kinds in space, their distances
against closed forms and coal, the arm's links and the platform's body over the motion, the
statuses and the re-check, self-collision, and bad input."""

from __future__ import annotations

import math
from pathlib import Path

import coal
import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.algorithms import auto
from mobile_ik.collisions import CollisionScene, joints_along
from mobile_ik.obstacles import KINDS, ObstacleKind

ROOT = Path(__file__).resolve().parents[1]
RTR = str(ROOT / "urdf" / "rtr_collision.urdf")
STL = ROOT / "urdf" / "meshes" / "rrr_shoulder.stl"


def problem(obstacles: list[ObstacleKind], **changes: object) -> mi.Problem:
    """The RTR arm (with collision geometry) on a unicycle whose body is a 0.6 × 0.4 × 0.3 box,
    the arm mounted on top of it; the target 3 m ahead, 1 m up."""
    arguments: dict[str, object] = dict(
        platform="unicycle",
        q0=[0.0, 0.0, 0.0],
        urdf=RTR,
        x0=[math.pi / 2, 0.5, math.pi / 2],
        harmonics=[1, 1],
        lambda0=[1.0, 1.0, 1.0, -0.1, -0.1, -0.1],
        target=[3.0, 0.0, 1.0],
        map_options={"joints": ["x2", "x1"]},
        mount=[0.0, 0.0, 0.3],
        platform_options={"body": [0.6, 0.4, 0.3]},
        obstacles=obstacles,
    )
    arguments.update(changes)
    return mi.Problem.create(**arguments)  # type: ignore[arg-type]


def coal_distance(shape: ObstacleKind, point: np.ndarray) -> float:
    """coal's distance from a point (a tiny sphere, its radius added back) to the shape."""
    geometry, placement = shape.geometry()
    eye = np.eye(3)
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    here = coal.Transform3s(eye, np.asarray(point, dtype=float))
    there = coal.Transform3s(np.ascontiguousarray(placement[:3, :3]), np.ascontiguousarray(placement[:3, 3]))
    return float(coal.distance(coal.Sphere(1e-3), here, geometry, there, request, result)) + 1e-3


def test_the_kinds_are_one_registry() -> None:
    assert {"disc", "box", "sphere", "cylinder", "mesh"} <= set(KINDS)
    assert KINDS.get("sphere") is mi.Sphere and KINDS.get("cylinder") is mi.Cylinder


def test_distances_are_the_closed_forms_and_coals() -> None:
    box, sphere = mi.Box((0.0, 0.0, 0.5), (2.0, 1.0, 1.5)), mi.Sphere((1.0, 2.0, 1.0), 0.5)
    cylinder = mi.Cylinder((-1.0, 0.0), 0.3, 0.8)
    points = np.array([[1.0, 0.5, 2.0], [3.0, 2.0, 1.0], [1.0, 0.5, 1.0], [-1.0, 0.0, 1.2], [-1.5, 0.4, 0.4]])
    expected_box = [0.5, math.hypot(1.0, 1.0), -0.5, 1.0, math.hypot(1.5, 0.1)]
    np.testing.assert_allclose(box.distance(points), expected_box, rtol=0, atol=1e-15)
    centre = np.array(sphere.center)
    np.testing.assert_allclose(
        sphere.distance(points), np.linalg.norm(points - centre, axis=1) - 0.5, atol=1e-15
    )
    radial = np.hypot(points[:, 0] + 1.0, points[:, 1]) - 0.3
    expected_cylinder = [
        math.hypot(radial[0], 1.2),
        math.hypot(radial[1], 0.2),
        math.hypot(radial[2], 0.2),
        0.4,
        radial[4],
    ]
    np.testing.assert_allclose(cylinder.distance(points), expected_cylinder, rtol=0, atol=1e-15)
    for shape in (box, sphere, cylinder):
        outside = [p for p, d in zip(points, shape.distance(points)) if d > 0.01]
        for point in outside:  # coal's GJK to 1e-6
            assert abs(coal_distance(shape, point) - shape.distance(point[None])[0]) < 1e-6


def test_floor_sections_are_what_the_footprint_keeps_out_of() -> None:
    assert mi.Cylinder((1.0, 2.0), 0.3, 1.0).floor() == (0.0, 1.0, 2.0, 0.3, 0.0)
    assert mi.Box((0.0, 0.0, 0.7), (1.0, 1.0, 0.8)).floor() is None  # a table top: the platform passes under
    assert mi.Box((0.0, 0.0, 0.0), (1.0, 2.0, 0.8)).floor() == (1.0, 0.0, 0.0, 1.0, 2.0)
    assert mi.Sphere((0.0, 0.0, 0.3), 0.5).floor() == pytest.approx((0.0, 0.0, 0.0, 0.4, 0.0), abs=1e-15)
    assert mi.Sphere((0.0, 0.0, 0.6), 0.5).floor() is None
    assert not mi.Box((0.0, 0.0), (1.0, 1.0)).spatial and mi.Box((0, 0, 0), (1, 1, 1)).spatial


@pytest.mark.parametrize(
    ("table", "key", "reason"),
    [
        ({"kind": "box", "min": [0, 0, 0], "max": [1, 1, 0]}, "obstacles[0].max", "must exceed min"),
        ({"kind": "box", "min": [0, 0, 0, 0], "max": [1, 1, 1, 1]}, "obstacles[0].min", "two numbers"),
        ({"kind": "box", "min": [0, 0, -2], "max": [1, 1, -1]}, "obstacles[0].max", "above the floor"),
        ({"kind": "sphere", "center": [0, 5, 1], "radius": 0.0}, "obstacles[0].radius", "> 0"),
        ({"kind": "sphere", "center": [0, 5], "radius": 1.0}, "obstacles[0].center", "3"),
        ({"kind": "cylinder", "center": [0, 5], "radius": 1.0, "height": -1}, "obstacles[0].height", "> 0"),
        ({"kind": "cylinder", "center": [0, 5], "radius": 1.0}, "obstacles[0].height", "needs"),
        ({"kind": "mesh", "file": "/nonexistent/x.stl"}, "obstacles[0].file", "no such file"),
        ({"kind": "mesh", "file": str(ROOT / "README.md")}, "obstacles[0].file", ".stl"),
    ],
)
def test_degenerate_shapes_are_refused_naming_key_and_value(
    table: dict[str, object], key: str, reason: str
) -> None:
    with pytest.raises(mi.ProblemError) as caught:
        problem([table])  # type: ignore[list-item]
    assert caught.value.key == key and reason in str(caught.value)


def test_a_mesh_that_is_not_a_mesh_or_too_large_is_refused(tmp_path: Path) -> None:
    fake = tmp_path / "x.stl"
    fake.write_bytes(b"solid nothing\nendsolid nothing\n")
    with pytest.raises(mi.ProblemError, match=r"no triangles|not a mesh"):
        mi.Mesh(str(fake))
    big = tmp_path / "big.stl"
    with big.open("wb") as out:
        out.truncate(mi.obstacles.MAX_MESH_BYTES + 1)
    with pytest.raises(mi.ProblemError, match="larger than 20 MiB"):
        mi.Mesh(str(big))


def test_a_problem_files_mesh_must_lie_in_its_folders(tmp_path: Path) -> None:
    text = (ROOT / "examples" / "table.toml").read_text().replace("../urdf/", f"{ROOT}/urdf/")
    inside = tmp_path / "scene"
    inside.mkdir()
    (inside / "shoulder.stl").write_bytes(STL.read_bytes())
    mesh = '\n[[obstacles]]\nkind = "mesh"\nfile = "{}"\nposition = [1.0, 3.0, 0.0]\n'
    (inside / "ok.toml").write_text(text + mesh.format("shoulder.stl"))
    loaded, _ = mi.load_problem(inside / "ok.toml")
    assert isinstance(loaded.obstacles[-1], mi.Mesh)
    assert loaded.obstacles[-1].bounds()[0][1] == pytest.approx(3.0 - 0.0831, abs=1e-3)
    (inside / "out.toml").write_text(text + mesh.format(str(STL)))  # outside the problem's folder
    with pytest.raises(mi.ProblemError) as caught:
        mi.load_problem(inside / "out.toml")
    assert caught.value.key == f"obstacles[{len(loaded.obstacles) - 1}].file" and "refused" in str(
        caught.value
    )


def test_the_scene_places_the_links_where_pinocchio_does() -> None:
    p = problem([mi.Sphere((5.0, 5.0, 1.0), 0.2)])
    scene = p.collision_scene
    assert [b.name for b in scene.bodies] == ["base_link", "column", "slider", "forearm", "tool", "platform"]
    q, x = np.array([[0.5, -0.2, 0.7]]), np.array([[0.3, 0.6, -0.4]])
    poses = scene.placements(q, x)
    tool = p.manipulator.tool_frame(q[0], x[0])[1]  # the tip frame's position, world
    # the tool link's sphere is centred on the tool frame
    np.testing.assert_allclose(poses[0, 4, :3, 3], tool, atol=1e-12)


def test_the_whole_body_penalty_gradient_against_central_differences() -> None:
    """∂ξ/∂z of the avoiding kinematics (footprint integral + the links' sampled penalty: coal's
    witness points, Pinocchio's joint Jacobians, the sensitivity S(t_k)) against central
    differences of ξ, step 1e-6, where a link enters a sphere."""
    p = problem([mi.Sphere((1.0, 0.1, 1.2), 0.4)])
    kin = p.kinematics(avoid=True)
    z = p.z0.copy()
    z[0] = 1.5
    evaluation = kin.evaluate(z)
    assert evaluation.penalty > 1e-3
    h = 1e-6
    differences = [
        (kin.evaluate(z + h * e).penalty - kin.evaluate(z - h * e).penalty) / (2 * h) for e in np.eye(z.size)
    ]
    np.testing.assert_allclose(evaluation.penalty_gradient, differences, rtol=1e-6, atol=1e-9)


def test_only_the_arm_could_hit_and_the_answer_keeps_clear() -> None:
    """A sphere in space above the route the footprint passes under: footprint only, the answer
    drives a link through it (the whole-body re-check finds it); with collisions (the default)
    the answer keeps clear, verified at 2,001 instants."""
    sphere = mi.Sphere((1.6, 0.0, 1.5), 0.3)
    footprint_only = mi.solve(problem([sphere], collisions=False))
    assert footprint_only.status is mi.Status.CONVERGED and footprint_only.clearance is None
    times = np.linspace(0.0, 1.0, 2001)
    whole = problem([sphere])
    _, qs = mi.simulate(whole, footprint_only.z, times)[:2]
    touched = whole.clearance_of(times, qs, joints_along(whole.x0, footprint_only.x, times))
    assert touched is not None and touched.distance < -0.05
    result = mi.verify(mi.solve(whole))
    assert result.status is mi.Status.CONVERGED and result.verified_error < 1e-9
    checked = result.verified_clearance
    assert checked is not None and checked.samples == 2001 and checked.distance > 0.0
    # the obstacle-free answer (auto's first) drives the arm through the sphere: refused, and the
    # answer is the whole-body avoiding search's (the sphere is in space: no footprint-only stage)
    assert any("the obstacle-free answer is refused" in event for event in result.events)
    assert not any("footprint-only" in event for event in result.events)
    assert "obstacle-free answer, clear" not in result.message


def test_a_clear_obstacle_free_answer_is_the_answer() -> None:
    """A sphere beside the route: ``auto``'s obstacle-free answer keeps clear, so it is the answer
    — the solve of the same problem without obstacles, to 1e-12 — and the independent re-check
    (2,001 instants, coal) finds it clear by the margin it was taken at, less 1 mm (the
    re-check's sweep allowance and integration differ from the solver's check)."""
    sphere = mi.Sphere((1.5, 1.6, 1.0), 0.3)
    result = mi.verify(mi.solve(problem([sphere])))
    free = mi.solve(problem([]))
    assert result.status is mi.Status.CONVERGED and result.verified_error < 1e-9
    assert "the obstacle-free answer, clear by" in result.message
    np.testing.assert_allclose(result.z, free.z, rtol=0, atol=1e-12)
    checked = result.verified_clearance
    assert checked is not None and checked.distance >= auto.FREE_MARGIN - 1e-3
    assert result.clearance is not None and result.clearance.distance >= auto.FREE_MARGIN


def test_a_footprint_only_answer_that_keeps_the_body_clear_is_the_answer() -> None:
    """A low box on the floor across the straight route: the obstacle-free answer drives the
    footprint through it (refused); the footprint-only answer goes round and keeps every body
    :data:`~mobile_ik.algorithms.auto.FREE_MARGIN` clear, so it is the answer, and the re-check
    agrees to 1 mm."""
    box = mi.Box((1.4, -0.5, 0.0), (1.8, 0.5, 0.2))
    result = mi.verify(mi.solve(problem([box])))
    assert result.status is mi.Status.CONVERGED and result.verified_error < 1e-9
    assert any("the obstacle-free answer is refused" in event for event in result.events)
    assert "the footprint-only answer, clear by" in result.message
    checked = result.verified_clearance
    assert checked is not None and checked.distance >= auto.FREE_MARGIN - 1e-3


def test_auto_ends_blocked_at_a_wall_it_cannot_reach_over() -> None:
    """The default, at the wall of the next test: every stage refused, the whole-body search ends
    ``blocked`` naming the body, the obstacle, the depth and the time; verify agrees."""
    wall = mi.Box((0.8, -10.0, 0.0), (1.0, 10.0, 5.0))
    result = mi.solve(problem([wall]))
    assert result.status is mi.Status.BLOCKED
    assert result.clearance is not None and result.clearance.obstacle == 0
    assert "obstacle 0" in result.message and "t = " in result.message and " m at " in result.message
    assert mi.verify(result).status is mi.Status.BLOCKED


def test_a_wall_the_arm_cannot_reach_over_ends_blocked() -> None:
    """A wall from the floor to 5 m across the route, the target 2 m behind it (the arm reaches
    1.5 m): no motion is clear; the avoiding pseudo-inverse ends blocked, naming the body, the
    obstacle, the depth and the time, and verify agrees."""
    wall = mi.Box((0.8, -10.0, 0.0), (1.0, 10.0, 5.0))
    result = mi.solve(problem([wall]), settings=mi.SolverSettings(algorithm="pseudoinverse"))
    assert result.status is mi.Status.BLOCKED
    found = result.clearance
    assert found is not None and found.distance < 0 and found.obstacle == 0
    assert "enters obstacle 0" in result.message and "t = " in result.message and " m at " in result.message
    assert mi.verify(result).status is mi.Status.BLOCKED


def test_a_clear_scene_converges_and_its_clearance_is_the_least_distance() -> None:
    """A sphere beside the route: converged and clear; the reported clearance is the least exact
    distance of every checked pair at the 2,001 instants of the verified motion, less the sweep
    allowance (at most millimetres)."""
    p = problem([mi.Sphere((1.5, 1.6, 1.0), 0.3)])
    result = mi.verify(mi.solve(p))
    assert result.status is mi.Status.CONVERGED
    checked = result.verified_clearance
    assert checked is not None and checked.distance > 0
    times = np.linspace(0.0, p.basis.horizon, 2001)
    _, qs = mi.simulate(p, result.z, times)[:2]
    scene = CollisionScene(p)
    poses = scene.placements(qs, joints_along(p.x0, result.x, times))
    sphere_geometry, placement = p.obstacles[0].geometry()
    brute = math.inf
    for k in range(2001):
        for b, body in enumerate(scene.bodies):
            brute = min(brute, coal_distance_between(body.geometry, poses[k, b], sphere_geometry, placement))
        for a, b in scene.pairs:
            other = scene.bodies[b].geometry
            brute = min(
                brute, coal_distance_between(scene.bodies[a].geometry, poses[k, a], other, poses[k, b])
            )
    assert brute - 0.005 < checked.distance <= brute + 1e-12


def coal_distance_between(g1: object, m1: np.ndarray, g2: object, m2: np.ndarray) -> float:
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    t1 = coal.Transform3s(np.ascontiguousarray(m1[:3, :3]), np.ascontiguousarray(m1[:3, 3]))
    t2 = coal.Transform3s(np.ascontiguousarray(m2[:3, :3]), np.ascontiguousarray(m2[:3, 3]))
    return float(coal.distance(g1, t1, g2, t2, request, result))


def test_a_start_in_collision_is_refused_naming_both_bodies() -> None:
    with pytest.raises(mi.ProblemError) as caught:
        problem([mi.Sphere((0.0, 0.5, 1.3), 0.1)])  # on the forearm (x1 = π/2: the arm along y)
    assert caught.value.key == "x0" and "link 'forearm' enters obstacle 0" in str(caught.value)
    with pytest.raises(mi.ProblemError) as caught:  # the platform's body in a box on the floor
        problem(
            [mi.Box((0.1, -1.0, 0.0), (0.5, 1.0, 0.2))],
            platform_options={"body": [0.6, 0.4, 0.3], "radius": 0.0},
        )
    assert caught.value.key == "q0" and "platform's body enters obstacle 0" in str(caught.value)


def test_a_folded_arm_is_refused_and_an_srdf_pair_is_honoured(tmp_path: Path) -> None:
    """x3 = π folds the forearm back through the column: refused, naming both links; the SRDF
    that disables the pair lets it pass; an SRDF naming a link the URDF lacks is refused."""
    folded = [0.3, 0.5, math.pi - 0.05]
    sphere = [mi.Sphere((5.0, 5.0, 1.0), 0.2)]
    with pytest.raises(mi.ProblemError) as caught:
        problem(sphere, x0=folded)
    assert caught.value.key == "x0" and "link 'column' enters the link 'forearm'" in str(caught.value)
    srdf = tmp_path / "rtr.srdf"
    srdf.write_text(
        '<robot name="rtr"><disable_collisions link1="column" link2="forearm" reason="test"/>'
        '<disable_collisions link1="base_link" link2="forearm" reason="test"/></robot>'
    )
    p = problem(sphere, x0=folded, srdf=srdf)
    assert ("column", "forearm") in p.disable_collisions
    srdf.write_text('<robot name="rtr"><disable_collisions link1="column" link2="elbow"/></robot>')
    with pytest.raises(mi.ProblemError) as caught:
        problem(sphere, x0=folded, srdf=srdf)
    assert caught.value.key == "srdf" and "'elbow'" in str(caught.value)


def test_collisions_default_on_only_with_geometry_and_obstacles_in_space() -> None:
    plain = str(ROOT / "urdf" / "rtr.urdf")
    assert problem([mi.Sphere((5.0, 5.0, 1.0), 0.2)]).collides
    assert not problem([mi.Disc((5.0, 5.0), 0.2)]).collides  # a floor region: the footprint's only
    assert not problem([mi.Sphere((5.0, 5.0, 1.0), 0.2)], urdf=plain).collides
    assert not problem([mi.Sphere((5.0, 5.0, 1.0), 0.2)], collisions=False).collides
    assert "collision_scene" not in problem([mi.Disc((5.0, 5.0), 0.2)]).__dict__


def test_a_result_with_a_link_clearance_round_trips(tmp_path: Path) -> None:
    wall = mi.Box((1.2, -1.0, 0.9), (1.4, 1.0, 2.5))
    result = mi.solve(problem([wall]), settings=mi.SolverSettings(algorithm="newton"))
    result.save(tmp_path / "r.json")
    back = mi.Result.load(tmp_path / "r.json")
    assert back.clearance == result.clearance and back.status is mi.Status.BLOCKED
    assert back.problem.obstacles == result.problem.obstacles and back.problem.body == (0.6, 0.4, 0.3)


def test_the_new_keys_round_trip_through_the_problem_file(tmp_path: Path) -> None:
    from mobile_ik.files import problem_from_tables, problem_tables

    srdf = tmp_path / "rtr.srdf"
    srdf.write_text('<robot name="rtr"><disable_collisions link1="base_link" link2="tool"/></robot>')
    p = problem([mi.Sphere((5.0, 5.0, 1.0), 0.2), mi.Cylinder((4.0, 4.0), 0.1, 0.5)], srdf=srdf)
    tables = problem_tables(p)
    assert tables["arm"]["disable_collisions"] == [["base_link", "tool"]] and "srdf" not in tables["arm"]
    assert tables["platform"]["body"] == [0.6, 0.4, 0.3]
    back, _ = problem_from_tables(tables, base=None, source="<test>")
    assert back == p and back.disable_collisions == p.disable_collisions


def test_the_plot_draws_each_bodys_clearance_over_the_motion() -> None:
    """The fifth panel's lines are coal's distances of each body at the plot's samples."""
    import matplotlib

    matplotlib.use("Agg")
    from mobile_ik.plots import figure

    p = problem([mi.Sphere((1.5, 1.6, 1.0), 0.3)])
    result = mi.solve(p, settings=mi.SolverSettings(algorithm="newton"))
    fig = figure(result, samples=41)
    panel = next(ax for ax in fig.axes if ax.get_gid() == "panel:clearance")
    lines = {line.get_gid(): line for line in panel.get_lines() if line.get_gid()}
    t, q, _ = mi.simulate(p, result.z, 41)
    series = p.collision_scene.series(q, joints_along(p.x0, result.x, t))
    assert set(series) <= {gid.split(":", 1)[1] for gid in lines}
    for name, distance in series.items():
        np.testing.assert_allclose(lines[f"body-clearance:{name}"].get_ydata(), distance, rtol=0, atol=1e-12)


def test_a_replaced_start_is_the_penalty_s_own() -> None:
    """Problem.replace shares the collision scene; the whole-body penalty moves the joints from
    the replaced x0, as a problem built afresh does."""
    sphere = [mi.Sphere((1.0, 0.1, 1.2), 0.4)]
    x0 = [0.4, 0.6, 1.4]
    shared, fresh = problem(sphere).replace(x0=x0), problem(sphere, x0=x0)
    z = fresh.z0.copy()
    z[0] = 1.5
    a, b = shared.kinematics(avoid=True).evaluate(z), fresh.kinematics(avoid=True).evaluate(z)
    assert a.penalty > 0 and a.penalty == b.penalty
    np.testing.assert_array_equal(a.penalty_gradient, b.penalty_gradient)


def test_a_problem_with_its_scene_pickles_and_checks_the_same() -> None:
    import pickle

    p = problem([mi.Sphere((1.5, 1.6, 1.0), 0.3)])
    times = np.linspace(0.0, 1.0, 11)
    qs, xs = np.tile(p.q0, (11, 1)), np.tile(p.x0, (11, 1))
    before = p.clearance_of(times, qs, xs)
    back = pickle.loads(pickle.dumps(p))
    assert back == p and "collision_scene" not in back.__dict__
    assert back.clearance_of(times, qs, xs) == before
