"""The ANYmal D model against the URDF, and standing under PD in MJX."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from envs import anymal_d
from tests.conftest import DATA

URDF = DATA / "anymal_d.urdf"


def _rpy_matrix(rpy):
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _axis_angle(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _floats(text, default="0 0 0"):
    return np.array([float(v) for v in (text or default).split()])


def urdf_link_poses(joint_angles: dict[str, float]):
    """World (R, p) of every URDF link with the base at the origin, by the URDF's own joint chain."""
    root = ET.parse(URDF).getroot()
    by_child = {}
    for joint in root.iter("joint"):
        origin = joint.find("origin")
        axis = joint.find("axis")
        by_child[joint.find("child").get("link")] = (
            joint.find("parent").get("link"), joint.get("name"), joint.get("type"),
            _floats(origin.get("xyz") if origin is not None else None),
            _floats(origin.get("rpy") if origin is not None else None),
            _floats(axis.get("xyz") if axis is not None else None, "1 0 0"))
    poses = {"base": (np.eye(3), np.zeros(3))}

    def pose(link):
        if link not in poses:
            parent, name, kind, xyz, rpy, axis = by_child[link]
            rot, pos = pose(parent)
            local = _rpy_matrix(rpy)
            if kind == "revolute":
                local = local @ _axis_angle(axis, joint_angles.get(name, 0.0))
            poses[link] = (rot @ local, pos + rot @ xyz)
        return poses[link]

    for link in by_child:
        pose(link)
    return root, poses


def test_mjcf_compiles_and_mjx_accepts_it(platform_model):
    mjx.put_model(platform_model)
    robot = mujoco.MjModel.from_xml_path(str(anymal_d.XML_PATH))
    assert robot.nu == anymal_d.NUM_JOINTS == 12
    names = [robot.joint(i).name for i in range(1, robot.njnt)]
    assert tuple(names) == anymal_d.JOINT_NAMES
    assert tuple(robot.actuator(i).name for i in range(robot.nu)) == anymal_d.JOINT_NAMES
    # No cylinder takes part in collisions (MJX cannot collide them).
    colliding = (robot.geom_contype | robot.geom_conaffinity) > 0
    assert not np.any(robot.geom_type[colliding] == mujoco.mjtGeom.mjGEOM_CYLINDER)
    for i in range(robot.nu):
        np.testing.assert_allclose(robot.actuator_ctrlrange[i], [-80, 80])


def test_total_mass_matches_urdf():
    robot = mujoco.MjModel.from_xml_path(str(anymal_d.XML_PATH))
    root, _ = urdf_link_poses({})
    urdf_mass = sum(float(m.get("value")) for m in root.iter("mass"))
    assert robot.body_subtreemass[1] == pytest.approx(urdf_mass, abs=1e-3)
    assert urdf_mass == pytest.approx(anymal_d.TOTAL_MASS, abs=0.1)


def _at_default_pose():
    """(MjModel, MjData) of our MJCF and (URDF root, link poses) of the URDF, both at the default
    pose with the base at the origin."""
    robot = mujoco.MjModel.from_xml_path(str(anymal_d.XML_PATH))
    data = mujoco.MjData(robot)
    data.qpos[:7] = [0, 0, 0, 1, 0, 0, 0]
    data.qpos[7:] = anymal_d.DEFAULT_JOINT_POS
    mujoco.mj_kinematics(robot, data)
    root, poses = urdf_link_poses(dict(zip(anymal_d.JOINT_NAMES, anymal_d.DEFAULT_JOINT_POS)))
    return robot, data, root, poses


def _urdf_foot_collision(root, poses, leg: str, shape: str):
    """The URDF's collision `shape` element of leg's FOOT link, its world centre and the link's
    world rotation."""
    link = root.find(f"link[@name='{leg}_FOOT']")
    collision = [c for c in link.iter("collision") if c.find(f"geometry/{shape}") is not None][0]
    rot, pos = poses[f"{leg}_FOOT"]
    centre = pos + rot @ _floats(collision.find("origin").get("xyz"))
    return collision.find(f"geometry/{shape}"), centre, rot


def test_feet_at_default_pose_match_urdf():
    robot, data, root, poses = _at_default_pose()
    for leg, geom in zip(anymal_d.LEGS, anymal_d.FOOT_GEOMS):
        _, urdf_centre, _ = _urdf_foot_collision(root, poses, leg, "sphere")
        np.testing.assert_allclose(data.geom_xpos[robot.geom(geom).id], urdf_centre, atol=1e-4)
        depth = -(data.geom_xpos[robot.geom(geom).id][2] - anymal_d.FOOT_RADIUS)
        assert depth == pytest.approx(anymal_d.DEFAULT_FOOT_DEPTH, abs=5e-4)


def test_shank_capsules_lie_on_the_urdf_shank_cylinders():
    robot, data, root, poses = _at_default_pose()
    for leg, name in zip(anymal_d.LEGS, anymal_d.SHANK_GEOMS):
        cylinder, centre, rot = _urdf_foot_collision(root, poses, leg, "cylinder")
        axis = rot[:, 2]  # the cylinder's origin has no rotation: along the link's z
        half = float(cylinder.get("length")) / 2
        geom = robot.geom(name)
        assert geom.size[0] == pytest.approx(float(cylinder.get("radius")))
        geom_axis = data.geom_xmat[geom.id].reshape(3, 3)[:, 2]
        for sign in (-1, 1):
            end = data.geom_xpos[geom.id] + sign * geom.size[1] * geom_axis
            along = float((end - centre) @ axis)
            assert abs(along) <= half
            np.testing.assert_allclose(end, centre + along * axis, atol=1e-4)


def test_mirror_maps_are_involutions_and_map_the_default_pose():
    for perm, sign in ((anymal_d.MIRROR_LR_PERM, anymal_d.MIRROR_LR_SIGN),
                       (anymal_d.MIRROR_FB_PERM, anymal_d.MIRROR_FB_SIGN)):
        x = np.random.default_rng(0).normal(size=12)
        once = sign * x[perm]
        np.testing.assert_allclose(sign * once[perm], x)
        np.testing.assert_allclose(sign * anymal_d.DEFAULT_JOINT_POS[perm], anymal_d.DEFAULT_JOINT_POS)
    robot = mujoco.MjModel.from_xml_path(str(anymal_d.XML_PATH))
    lo, hi = robot.jnt_range[1:, 0], robot.jnt_range[1:, 1]
    haa = np.arange(0, 12, 3)
    # Left-right mirrors the HAA ranges (negated and swapped); front-back keeps them.
    lr, fb = anymal_d.MIRROR_LR_PERM[haa], anymal_d.MIRROR_FB_PERM[haa]
    np.testing.assert_allclose(-hi[lr], lo[haa], atol=1e-6)
    np.testing.assert_allclose(lo[fb], lo[haa], atol=1e-6)


def test_stands_under_pd_on_flat_ground_in_mjx(platform_model):
    """Two seconds at the default pose with kp 80, kd 2 on the heightfield's spawn platform: no fall,
    no drift beyond a few cm."""
    mx = mjx.put_model(platform_model)
    data = mujoco.MjData(platform_model)
    mujoco.mj_resetDataKeyframe(platform_model, data, 0)
    dx = mjx.put_data(platform_model, data)
    target = jnp.asarray(anymal_d.DEFAULT_JOINT_POS)

    def physics_step(dx, _):
        torque = 80.0 * (target - dx.qpos[7:]) - 2.0 * dx.qvel[6:]
        torque = jnp.clip(torque, -anymal_d.EFFORT_LIMIT, anymal_d.EFFORT_LIMIT)
        dx = mjx.step(mx, dx.replace(ctrl=torque))
        return dx, dx.qpos[:3]

    steps = int(round(2.0 / platform_model.opt.timestep))
    _, trajectory = jax.jit(lambda d: jax.lax.scan(physics_step, d, None, length=steps))(dx)
    trajectory = np.asarray(trajectory)
    assert np.all(np.isfinite(trajectory))
    assert np.linalg.norm(trajectory[-1, :2] - trajectory[0, :2]) < 0.03
    # Settles on its feet: above 0.5 m, and still by the end (last 0.5 s moves under 5 mm).
    assert trajectory[-1, 2] > 0.5
    assert np.ptp(trajectory[-steps // 4:, 2]) < 0.005


def _sphere_by_a_stone(centre, radius):
    """A free sphere by a 1 m stone (columns x >= 0.02 m) on a 2 cm heightfield, whose side is the
    one-cell slope a heightfield makes of it (x = 0.016 m at 20 cm below the stone's top)."""
    return _in_mjx(*_geom_by_a_stone(centre, mujoco.mjtGeom.mjGEOM_SPHERE, [radius, 0, 0]))


def _in_mjx(model, qpos):
    return mjx.put_model(model), mjx.make_data(model).replace(qpos=jnp.asarray(qpos, jnp.float32))


def _geom_by_a_stone(centre, geom_type, size, quat=(1.0, 0, 0, 0)):
    """(MjModel, qpos) of `_sphere_by_a_stone`'s scene for a free geom of any type, size and
    orientation (w, x, y, z)."""
    n = 21
    heights = np.zeros((n, n))
    heights[:, n // 2 + 1:] = 1.0
    spec = mujoco.MjSpec()
    spec.add_hfield(name="wall", nrow=n, ncol=n, userdata=heights.ravel().tolist(),
                    size=[0.2, 0.2, 1.0, 0.3])
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="wall",
                            pos=[0.0, 0.0, -1.0], contype=0, conaffinity=1)
    body = spec.worldbody.add_body(name="sphere")
    body.add_freejoint()
    body.add_geom(type=geom_type, size=size, contype=1, conaffinity=0, mass=0.1)
    model = spec.compile()
    model.hfield_data[:] = heights.ravel()
    return model, np.concatenate([centre, quat])


def _touching(centre, radius, collider="surface", contacts=4, scene=None):
    """dist [k], pos [k, 3], normal [k, 3] of the sphere's contacts by `collider`
    (`hfield_contacts.COLLIDERS`) keeping up to `contacts` per pair; `scene`: another geom's
    (model, data) instead of the sphere's."""
    from envs import hfield_contacts

    model, data = scene if scene is not None else _sphere_by_a_stone(centre, radius)
    hfield_contacts.use(collider, contacts)
    try:  # a fresh function per call: the collider table is read when a function is traced
        contact = jax.jit(lambda m, d: mjx.forward(m, d))(model, data)._impl.contact
    finally:
        hfield_contacts.use("surface")
    touching = np.asarray(contact.dist) < 0
    return (np.asarray(contact.dist)[touching], np.asarray(contact.pos)[touching],
            np.asarray(contact.frame)[touching][:, 0])


def test_sphere_heightfield_contacts_follow_the_surface():
    foot, knee = anymal_d.FOOT_RADIUS, 0.06
    # A foot 1 cm from the stone's side in the pit: MJX reports most of a metre deep (the sphere
    # launches), bounded the radius; ours the depth that 1 cm leaves, pushing the foot away from
    # the wall (-x).
    centre = np.array([0.006, 0.003, -0.2])
    assert _touching(centre, foot, "mjx")[0].min() < -0.5
    np.testing.assert_allclose(_touching(centre, foot, "bounded_mjx")[0].min(), -foot, atol=1e-6)
    dist, pos, normal = _touching(centre, foot)
    np.testing.assert_allclose(dist.min(), -(foot - 0.010), atol=1e-3)
    assert np.all(np.linalg.norm(pos - centre, axis=1) <= foot + 1e-6)
    assert np.all(normal[:, 0] < -0.9)
    # A knee sphere 30 cm above the stone's edge touches nothing; MJX finds it a metre deep (the
    # bound leaves it at the radius).
    centre = np.array([0.015, 0.0, 0.3])
    assert _touching(centre, knee, "mjx")[0].min() < -0.5
    assert _touching(centre, knee)[0].size == 0
    # A buried centre (inside the stone) gets one contact at the radius's depth, out the nearest way.
    dist, _, normal = _touching(np.array([0.1, 0.003, -0.01]), foot)
    np.testing.assert_allclose(dist, [-foot], atol=1e-6)
    np.testing.assert_allclose(normal[0], [0.0, 0.0, 1.0], atol=1e-3)
    # On the stone's flat top, 2 mm deep: MJX's contact depths (one of its four may repeat a
    # point), the deepest pushing straight up.
    centre = np.array([0.1, 0.003, foot - 0.002])
    ours, theirs = _touching(centre, foot), _touching(centre, foot, "mjx")
    np.testing.assert_allclose(ours[0].min(), -0.002, atol=1e-4)
    assert np.all(np.min(np.abs(ours[0][:, None] - theirs[0][None]), axis=1) < 1e-4)
    assert len(theirs[0]) - 1 <= len(ours[0]) <= len(theirs[0])
    deepest = ours[2][np.argmin(ours[0])]
    np.testing.assert_allclose(deepest, [0.0, 0.0, 1.0], atol=1e-3)
    from envs import hfield_contacts
    with pytest.raises(ValueError, match="sphere-heightfield collider"):
        hfield_contacts.use("prisms")
    with pytest.raises(ValueError, match="sphere_contacts must be one of"):
        hfield_contacts.use("surface", 3)


@pytest.mark.parametrize("contacts", [2, 1])
def test_fewer_sphere_contacts_keep_the_deepest(contacts):
    """With fewer contact slots per sphere (`sim.sphere_contacts`) the deepest contact stays, and
    what is kept is among the four-slot contacts: by the wall, buried, on the top, on and beside
    its edge."""
    foot = anymal_d.FOOT_RADIUS
    for centre in ([0.006, 0.003, -0.2], [0.1, 0.003, -0.01], [0.1, 0.003, foot - 0.002],
                   [0.021, 0.003, foot - 0.003], [0.012, 0.003, 0.01]):
        full, fewer = _touching(np.array(centre), foot), _touching(np.array(centre), foot,
                                                                   contacts=contacts)
        assert 1 <= len(fewer[0]) <= min(contacts, len(full[0])), centre
        np.testing.assert_allclose(fewer[0].min(), full[0].min(), atol=1e-6)
        gaps = np.linalg.norm(fewer[1][:, None] - full[1][None], axis=-1).min(axis=1)
        assert np.all(gaps < 1e-6), centre


def test_capsule_heightfield_contacts_at_a_stones_edge():
    """A shank-sized capsule leaning over the stone's edge, its lower end in the pit: one contact
    at the edge, as deep as the capsule's radius less its segment's distance from the edge where
    one of its sampled spheres is closest (and at most 0.34 r shallower between two), pushing it
    away from the edge, perpendicular to its axis; clear of the edge, none; flat on the stone's
    top, MuJoCo's own capsule-heightfield depth."""
    from envs import hfield_contacts

    radius, half = 0.0175, 0.13
    tilt = np.pi / 6  # the axis (sin, 0, cos) leans over the stone (+x)
    quat = (np.cos(tilt / 2), 0.0, np.sin(tilt / 2), 0.0)
    axis = np.array([np.sin(tilt), 0, np.cos(tilt)])
    away = np.array([-np.cos(tilt), 0, np.sin(tilt)])  # perpendicular to it, off the stone
    edge = np.array([0.02, 0.003, 0.0])
    spacing = 2 * half / (hfield_contacts.CAPSULE_SAMPLES - 1)

    def contacts(gap, along):
        centre = edge + gap * away - along * axis
        scene = _geom_by_a_stone(centre, mujoco.mjtGeom.mjGEOM_CAPSULE, [radius, half, 0], quat)
        return _touching(None, None, scene=_in_mjx(*scene))

    # The edge nearest a sampled sphere (`along` = half a spacing from the middle), and midway
    # between two.
    dist, pos, normal = contacts(0.01, spacing / 2)
    assert dist.shape == (1,)
    np.testing.assert_allclose(dist[0], -(radius - 0.01), atol=5e-4)
    np.testing.assert_allclose(normal[0], away, atol=0.05)
    assert np.linalg.norm(pos[0] - edge) < 0.01
    dist_mid, *_ = contacts(0.01, 0.0)
    assert -(radius - 0.01) - 1e-4 <= dist_mid[0] <= -(radius - 0.01) + 0.34 * radius
    assert contacts(0.03, spacing / 2)[0].size == 0
    # Flat on the stone's top, 2 mm deep (axis along y), against MuJoCo's C collider.
    flat = (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0)
    centre = np.array([0.12, 0.0, radius - 0.002])
    model, qpos = _geom_by_a_stone(centre, mujoco.mjtGeom.mjGEOM_CAPSULE, [radius, 0.08, 0], flat)
    dist, _, normal = _touching(None, None, scene=_in_mjx(model, qpos))
    np.testing.assert_allclose(dist, [-0.002], atol=1e-4)
    np.testing.assert_allclose(normal[0], [0, 0, 1], atol=1e-3)
    c_data = mujoco.MjData(model)
    c_data.qpos[:] = qpos
    mujoco.mj_forward(model, c_data)
    np.testing.assert_allclose(c_data.contact.dist[:c_data.ncon].min(), -0.002, atol=2e-4)
    with pytest.raises(ValueError, match="beyond the heightfield capsule collider"):
        hfield_contacts.check_capsule("LF_SHANK", radius, 0.3)


def test_closest_point_on_triangle_against_sampling():
    from envs import hfield_contacts

    rng = np.random.default_rng(0)
    point = rng.normal(size=3)
    a, b, c = (rng.normal(size=(300, 3)) for _ in range(3))
    closest = np.asarray(hfield_contacts.closest_point_on_triangle(
        jnp.asarray(point), jnp.asarray(a), jnp.asarray(b), jnp.asarray(c)))
    # On its triangle: barycentric weights in [0, 1].
    for q, ta, tb, tc in zip(closest, a, b, c):
        weights, *_ = np.linalg.lstsq(np.stack([tb - ta, tc - ta], axis=1), q - ta, rcond=None)
        assert weights.min() > -1e-4 and weights.sum() < 1 + 1e-4
    # No point of the triangle is closer (a 100 x 100 barycentric sampling of each).
    u, v = np.meshgrid(np.linspace(0, 1, 100), np.linspace(0, 1, 100))
    u, v = u[u + v <= 1], v[u + v <= 1]
    samples = a[:, None] + u[:, None] * (b - a)[:, None] + v[:, None] * (c - a)[:, None]
    sampled = np.linalg.norm(samples - point, axis=-1).min(axis=1)
    assert np.all(np.linalg.norm(closest - point, axis=-1) <= sampled + 1e-5)
