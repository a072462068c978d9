"""The hexapod: a procedural URDF after the LpzRobots `Hexapod`, and its PyBullet world.

Conventions (documented in docs/hexapod.md and tested in tests/test_hexapod_conventions.py):

- Legs are numbered back to front, even = right (−y), odd = left (+y):
  0 RR, 1 RL, 2 MR, 3 ML, 4 FR, 5 FL. Tripods {0, 3, 4} and {1, 2, 5}.
- Each leg has two actuated hip axes: lift (+ = foot up) and swing (+ = foot forward, +x).
- 12 sensors x and 12 motor commands y, both ordered [lift0, swing0, lift1, swing1, …, lift5, swing5].
  Sensor i = joint angle / limit (+ noise), clipped to [−1, 1]; motor command y ∈ [−1, 1] gives the
  servo set-point θ* = y·limit (limits: lift ±π/8, swing ±π/4 by default).
- The servo (`RobotParams.servo`):
  'position' (the default) is Bullet's position motor with positionGain = servo_rate·dt and
  velocityGain 1, so the joint velocity target is servo_rate·(θ* − θ) at any physics step (a
  first-order lag with time constant 1/servo_rate), with the torque capped at max_torque;
  'lpz' is LpzRobots' velocity servo (`OneAxisServoVel`): the same velocity target, but the torque
  cap is max_torque·tanh(|θ* − θ|/limit + servo_damp), recomputed every physics step — near its
  set-point the servo is weak and the body can push the joint ("body feeling");
  'pd' is a torque-level PD law, τ = clip(servo_kp·(θ* − θ) − servo_kd·θ̇, ±max_torque), applied
  every physics step with Bullet's motors off (a spring-damper the body can deflect).
- Reward = forward (+x) displacement of the trunk over a control interval divided by its length.
"""

import contextlib
import ctypes
import functools
import math
import os
import sys
import tempfile
from dataclasses import dataclass

import numpy as np

from homeo.errors import HomeoError


def _flush_c_stdio():
    """fflush(NULL): write out what C code has buffered on every stdio stream."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


# The file descriptors C's stdio writes to. Not `sys.stdout.fileno()`: in a Jupyter kernel that is a
# copy of the kernel's original stdout, while fd 1 itself is a pipe that ipykernel forwards into the
# cell's output, so silencing `fileno()` would let Bullet's lines through onto every page.
C_STDOUT, C_STDERR = 1, 2


@contextlib.contextmanager
def _quiet(fd):
    """Silence what the Bullet library prints on file descriptor `fd` (its build time on stderr at
    import, a stray 'argv[0]=' on stdout at connect): those lines come from C, below Python's
    sys.stdout/sys.stderr, so the descriptor itself is pointed at /dev/null meanwhile."""
    for stream in (sys.stdout, sys.stderr):  # what Python has buffered goes out before, not into null
        with contextlib.suppress(AttributeError, OSError, ValueError):
            stream.flush()
    _flush_c_stdio()
    try:
        saved = os.dup(fd)
    except OSError:  # no such descriptor (a daemon with closed stdio): nothing to silence
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        _flush_c_stdio()  # C's buffered lines would otherwise appear after the redirect ends
        os.dup2(saved, fd)
        os.close(saved)


with _quiet(C_STDERR):
    import pybullet
import pybullet_data  # noqa: E402
from pybullet_utils.bullet_client import BulletClient  # noqa: E402

LEG_NAMES = ("RR", "RL", "MR", "ML", "FR", "FL")
TRIPODS = ((0, 3, 4), (1, 2, 5))
N_LEGS = 6
N_JOINTS = 12


def lift_index(leg):
    """Position of leg `leg`'s lift angle in the sensor and motor vectors."""
    return 2 * leg


def swing_index(leg):
    """Position of leg `leg`'s swing angle in the sensor and motor vectors."""
    return 2 * leg + 1


@dataclass(frozen=True)
class RobotParams:
    """Geometry, masses, servos and sensors of the hexapod (lengths in m, masses in kg, angles in rad).

    Numbers after the LpzRobots `Hexapod`: trunk 1.0 × 0.333 × 0.125, 70 % of 1 kg in the trunk,
    hips at x ∈ {−0.455, −0.005, 0.446}, y = ∓0.167, 0.042 below the trunk centre, back and front
    legs splayed 15°, coxa and tibia capsules of length 0.3.
    """

    trunk_length: float = 1.0
    trunk_width: float = 0.333
    trunk_height: float = 0.125
    trunk_mass: float = 0.7
    hip_x: tuple = (-0.455, -0.005, 0.446)
    hip_y: float = 0.167
    hip_z: float = -0.042
    splay: float = math.radians(15.0)
    coxa_length: float = 0.3
    coxa_radius: float = 0.04
    coxa_mass: float = 0.025
    tibia_length: float = 0.3
    tibia_radius: float = 0.0375
    tibia_mass: float = 0.025
    lift_limit: float = math.pi / 8
    swing_limit: float = math.pi / 4
    servo_rate: float = 15.0
    max_torque: float = 3.0
    knee: str = "rigid"
    knee_stiffness: float = 1.2
    knee_damping: float = 0.01
    knee_limit: float = math.pi / 4
    back_box: bool = True
    sensor_noise: float = 0.05
    servo: str = "position"
    servo_damp: float = 0.0
    servo_kp: float = 8.0
    servo_kd: float = 0.2

    def __post_init__(self):
        """A bad value is one line naming the field (the environment file's `robot.*` keys are
        checked the same way by `sim.config` before they get here)."""
        for name, choices in (("servo", SERVOS), ("knee", KNEES)):
            if getattr(self, name) not in choices:
                raise HomeoError(
                    f"RobotParams.{name}: expected one of {', '.join(map(repr, choices))}, "
                    f"got {getattr(self, name)!r}"
                )
        for name, low, high, open_low in (
            ("servo_rate", 0.0, math.inf, True),
            ("max_torque", 0.0, math.inf, True),
            ("servo_damp", 0.0, 1.0, False),
            ("servo_kp", 0.0, math.inf, False),
            ("servo_kd", 0.0, math.inf, False),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise HomeoError(f"RobotParams.{name}: expected a finite number, got {v!r}")
            if not ((v > low if open_low else v >= low) and v <= high):
                bounds = f"{'(' if open_low else '['}{low:g}, {high:g}{')' if high == math.inf else ']'}"
                raise HomeoError(f"RobotParams.{name}: expected a value in {bounds}, got {v!r}")


SERVOS = ("position", "lpz", "pd")
KNEES = ("rigid", "spring")


@dataclass(frozen=True)
class PhysicsParams:
    """The PyBullet world: fixed physics step dt (s), solver iterations, gravity (m/s²), friction."""

    dt: float = 0.01
    solver_iterations: int = 50
    gravity: float = -9.81
    friction: float = 1.0
    settle_time: float = 1.0


MAX_SUBSTEPS = 10_000  # physics steps per control step: more is a run that only looks hung


def check_interval(where, control_interval, dt):
    """The physics steps per control step, control_interval / dt, when it is a whole number from 1 to
    `MAX_SUBSTEPS`; else a one-line `HomeoError` naming `where`. The one check of the control
    interval: environment files, experiment files, the master and the gymnasium environment."""
    ratio = control_interval / dt if dt > 0 else math.inf
    n = round(ratio) if math.isfinite(ratio) else 0
    if n < 1 or abs(ratio - n) > 1e-9:
        raise HomeoError(
            f"{where}: control_interval: expected a whole multiple of physics.dt ({dt!r}), got {control_interval!r}"
        )
    if n > MAX_SUBSTEPS:
        raise HomeoError(
            f"{where}: control_interval: expected at most {MAX_SUBSTEPS} physics steps of {dt!r} s per "
            f"control step, got {control_interval!r} s ({n})"
        )
    return int(n)


def forward_reward(prev_pose, pose, h, kind="forward_x"):
    """The reward r of one control interval from the trunk poses (x, y, z, roll, pitch, yaw) at its
    start and end: the forward displacement / h.

    'forward_x': along the world's +x axis (the direction the robot faces at t = 0).
    'heading': along the trunk's own heading at the start of the interval, (Δx cos ψ + Δy sin ψ)/h.
    A controller that sees only joint angles cannot know which way the world's +x lies; once the
    robot has turned, 'forward_x' pays for walking backward, 'heading' still pays for walking forward.
    """
    dx, dy = pose[0] - prev_pose[0], pose[1] - prev_pose[1]
    if kind == "forward_x":
        return dx / h
    yaw = prev_pose[5]
    return (dx * math.cos(yaw) + dy * math.sin(yaw)) / h


# ---------------------------------------------------------------------------------------------
# The URDF, generated from the parameters
# ---------------------------------------------------------------------------------------------

HIP_MASS = 5e-3  # the small link between the two hip axes (URDF has no universal joint)


def _box_inertia(m, a, b, c):
    return m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12


def _capsule_inertia(m, r, length):
    """Inertia of a solid cylinder of radius r and length `length` along z (caps neglected)."""
    ixx = m * (3 * r * r + length * length) / 12
    return ixx, ixx, m * r * r / 2


def _inertial(m, inertia, xyz="0 0 0", rpy="0 0 0"):
    ixx, iyy, izz = inertia
    return (
        f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{m!r}"/>'
        f'<inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/></inertial>'
    )


def _shape(kind, geometry, xyz="0 0 0", rpy="0 0 0", rgba=None):
    material = f'<material name="c{rgba}"><color rgba="{rgba}"/></material>' if rgba else ""
    return f'<{kind}><origin xyz="{xyz}" rpy="{rpy}"/><geometry>{geometry}</geometry>{material}</{kind}>'


def leg_frames(p):
    """Per leg: hip position (x, y, z) in the trunk frame and the yaw of its outward direction u."""
    frames = []
    for leg in range(N_LEGS):
        row, right = leg // 2, leg % 2 == 0
        base = -math.pi / 2 if right else math.pi / 2
        splay = {0: -1.0, 1: 0.0, 2: 1.0}[row] * p.splay  # back legs backward, front legs forward
        yaw = base - splay if right else base + splay
        frames.append(((p.hip_x[row], -p.hip_y if right else p.hip_y, p.hip_z), yaw))
    return frames


def hexapod_urdf(p):
    """The URDF text of the hexapod for parameters `p` (a `RobotParams`).

    Per leg, in a leg frame with x outward (u) and z up: swing joint about s·z (s = +1 right, −1
    left, so +swing moves the foot toward +x), a tiny link, lift joint about −y (= u × z, so +lift
    raises the foot), the coxa along x, the tibia hanging down from the coxa tip (rigid, or a
    passive knee about −y when `p.knee == "spring"`). The optional back box is a second,
    collision-only shape of the trunk (2.0 × 1.0 × 1.0 m, centre 0.65 m above the trunk centre).
    """
    L, W, H = p.trunk_length, p.trunk_width, p.trunk_height
    parts = [
        '<?xml version="1.0"?>',
        '<robot name="hexapod">',
        '<link name="trunk">',
        _inertial(p.trunk_mass, _box_inertia(p.trunk_mass, L, W, H)),
        _shape("visual", f'<box size="{L} {W} {H}"/>', rgba="0.85 0.55 0.2 1"),
        _shape("collision", f'<box size="{L} {W} {H}"/>'),
    ]
    if p.back_box:
        parts.append(_shape("collision", '<box size="2.0 1.0 1.0"/>', xyz="0 0 0.65"))
    parts.append("</link>")
    coxa_m = p.coxa_mass - HIP_MASS
    for leg, ((hx, hy, hz), yaw) in enumerate(leg_frames(p)):
        s = 1 if leg % 2 == 0 else -1
        n = f"leg{leg}"
        parts += [
            f'<link name="{n}_hip">{_inertial(HIP_MASS, (1e-5, 1e-5, 1e-5))}</link>',
            f'<joint name="{n}_swing" type="revolute"><parent link="trunk"/><child link="{n}_hip"/>'
            f'<origin xyz="{hx!r} {hy!r} {hz!r}" rpy="0 0 {yaw!r}"/><axis xyz="0 0 {s}"/>'
            f'<limit lower="{-p.swing_limit!r}" upper="{p.swing_limit!r}" effort="{p.max_torque!r}" velocity="100"/>'
            "</joint>",
            f'<link name="{n}_coxa">'
            + _inertial(
                coxa_m,
                _capsule_inertia(coxa_m, p.coxa_radius, p.coxa_length),
                xyz=f"{p.coxa_length / 2!r} 0 0",
                rpy=f"0 {math.pi / 2!r} 0",
            )
            + _shape(
                "visual",
                f'<capsule radius="{p.coxa_radius!r}" length="{p.coxa_length!r}"/>',
                xyz=f"{p.coxa_length / 2!r} 0 0",
                rpy=f"0 {math.pi / 2!r} 0",
                rgba="0.3 0.3 0.35 1",
            )
            + _shape(
                "collision",
                f'<capsule radius="{p.coxa_radius!r}" length="{p.coxa_length!r}"/>',
                xyz=f"{p.coxa_length / 2!r} 0 0",
                rpy=f"0 {math.pi / 2!r} 0",
            )
            + "</link>",
            f'<joint name="{n}_lift" type="revolute"><parent link="{n}_hip"/><child link="{n}_coxa"/>'
            '<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>'
            f'<limit lower="{-p.lift_limit!r}" upper="{p.lift_limit!r}" effort="{p.max_torque!r}" velocity="100"/>'
            "</joint>",
            f'<link name="{n}_tibia">'
            + _inertial(
                p.tibia_mass,
                _capsule_inertia(p.tibia_mass, p.tibia_radius, p.tibia_length),
                xyz=f"0 0 {-p.tibia_length / 2!r}",
            )
            + _shape(
                "visual",
                f'<capsule radius="{p.tibia_radius!r}" length="{p.tibia_length!r}"/>',
                xyz=f"0 0 {-p.tibia_length / 2!r}",
                rgba="0.2 0.2 0.25 1",
            )
            + _shape(
                "collision",
                f'<capsule radius="{p.tibia_radius!r}" length="{p.tibia_length!r}"/>',
                xyz=f"0 0 {-p.tibia_length / 2!r}",
            )
            + "</link>",
        ]
        if p.knee == "spring":
            parts.append(
                f'<joint name="{n}_knee" type="revolute"><parent link="{n}_coxa"/><child link="{n}_tibia"/>'
                f'<origin xyz="{p.coxa_length!r} 0 0"/><axis xyz="0 -1 0"/>'
                f'<limit lower="{-p.knee_limit!r}" upper="{p.knee_limit!r}" effort="100" velocity="100"/></joint>'
            )
        else:
            parts.append(
                f'<joint name="{n}_knee" type="fixed"><parent link="{n}_coxa"/><child link="{n}_tibia"/>'
                f'<origin xyz="{p.coxa_length!r} 0 0"/></joint>'
            )
    parts.append("</robot>")
    return "\n".join(parts)


# ---------------------------------------------------------------------------------------------
# The world
# ---------------------------------------------------------------------------------------------


class Hexapod:
    """The hexapod standing on a plane in its own headless PyBullet client.

    `sensors(noise)` → x (12), `set_motors(y)`, `step()` advances physics by one dt,
    `trunk_position()`, `pose()`, `upside_down()`. After construction the robot has settled for
    `physics.settle_time` seconds with zero commands (the rest posture).
    """

    def __init__(self, robot=RobotParams(), physics=PhysicsParams(), fixed_base=False):
        self.robot, self.physics = robot, physics
        with _quiet(C_STDOUT):
            self.client = BulletClient(connection_mode=pybullet.DIRECT)
        self._build(fixed_base)
        self._limits = np.array([robot.lift_limit, robot.swing_limit] * N_LEGS)
        self._targets = np.zeros(N_JOINTS)
        self.set_motors(np.zeros(N_JOINTS))
        for _ in range(int(round(physics.settle_time / physics.dt))):
            self.step()

    def _build(self, fixed_base):
        c, ph, rb = self.client, self.physics, self.robot
        c.resetSimulation()
        c.setPhysicsEngineParameter(
            fixedTimeStep=ph.dt,
            numSolverIterations=ph.solver_iterations,
            numSubSteps=0,
            deterministicOverlappingPairs=1,
        )
        c.setGravity(0, 0, ph.gravity)
        c.setAdditionalSearchPath(pybullet_data.getDataPath())
        # The floor: an infinite GEOM_PLANE collides (pybullet_data's plane.urdf collides as a
        # 200 × 200 m box, and a 1.2 m/s gait walks off its edge after ~80 s); plane.urdf stays as the
        # chequered picture only, with its collisions switched off.
        self.floor_picture = c.loadURDF("plane.urdf")
        c.setCollisionFilterGroupMask(self.floor_picture, -1, 0, 0)
        self.plane = c.createMultiBody(0, c.createCollisionShape(pybullet.GEOM_PLANE))
        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="hexapod_")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(hexapod_urdf(rb))
            foot = -rb.hip_z + rb.tibia_length + rb.tibia_radius
            self.body = c.loadURDF(
                path,
                [0, 0, foot + (0.3 if fixed_base else 0.005)],
                useFixedBase=fixed_base,
                flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
            )
        finally:
            os.remove(path)
        names = {c.getJointInfo(self.body, j)[1].decode(): j for j in range(c.getNumJoints(self.body))}
        self.joints = [names[f"leg{leg}_{axis}"] for leg in range(N_LEGS) for axis in ("lift", "swing")]
        self.knees = [names[f"leg{leg}_knee"] for leg in range(N_LEGS)] if rb.knee == "spring" else []
        self.tibias = [names[f"leg{leg}_knee"] for leg in range(N_LEGS)]  # tibia link index = its joint
        self._tibia_leg = {link: leg for leg, link in enumerate(self.tibias)}
        c.changeDynamics(self.plane, -1, lateralFriction=1.0)
        for link in range(-1, c.getNumJoints(self.body)):
            c.changeDynamics(self.body, link, lateralFriction=ph.friction)
        if self.knees:  # passive springs: switch the default velocity motor off, torques each step
            c.setJointMotorControlArray(
                self.body, self.knees, pybullet.VELOCITY_CONTROL, forces=[0.0] * N_LEGS
            )
        self._kp = [rb.servo_rate * ph.dt] * N_JOINTS
        self._kd = [1.0] * N_JOINTS
        self._force = [rb.max_torque] * N_JOINTS
        if rb.servo == "pd":  # torques every physics step: Bullet's velocity motors off
            c.setJointMotorControlArray(
                self.body, self.joints, pybullet.VELOCITY_CONTROL, forces=[0.0] * N_JOINTS
            )
        self._bind_fast_calls()

    def _bind_fast_calls(self):
        """The calls made every step, bound once to this client (skips BulletClient's lookup)."""
        cid = self.client._client
        self._get_joint_states = functools.partial(
            pybullet.getJointStates, self.body, self.joints, physicsClientId=cid
        )
        self._get_base = functools.partial(
            pybullet.getBasePositionAndOrientation, self.body, physicsClientId=cid
        )
        self._euler = functools.partial(pybullet.getEulerFromQuaternion, physicsClientId=cid)
        self._motor = functools.partial(
            pybullet.setJointMotorControlArray,
            self.body,
            self.joints,
            pybullet.POSITION_CONTROL,
            physicsClientId=cid,
        )
        self._step_simulation = functools.partial(pybullet.stepSimulation, physicsClientId=cid)
        self._torque = functools.partial(
            pybullet.setJointMotorControlArray,
            self.body,
            self.joints,
            pybullet.TORQUE_CONTROL,
            physicsClientId=cid,
        )

    def joint_angles(self):
        """The 12 hip angles (rad) in sensor order."""
        return np.array([s[0] for s in self._get_joint_states()])

    def state(self):
        """(joint angles, (x, y, z, roll, pitch, yaw), up_z) with one call per quantity."""
        pos, orn = self._get_base()
        qx, qy = orn[0], orn[1]
        return self.joint_angles(), (*pos, *self._euler(orn)), 1.0 - 2.0 * (qx * qx + qy * qy)

    def sensors(self, noise=None):
        """x = clip(θ/limit + noise, −1, 1) in sensor order; `noise` is an array of 12 or None."""
        x = self.joint_angles() / self._limits
        if noise is not None:
            x += noise
        return np.clip(x, -1.0, 1.0, out=x)

    def set_motors(self, y):
        """Servo set-points θ* = clip(y, −1, 1)·limit, in motor order."""
        t = self._targets
        np.minimum(y, 1.0, out=t)
        np.maximum(t, -1.0, out=t)
        np.multiply(t, self._limits, out=t)
        if self.robot.servo == "position":
            self._motor(
                targetPositions=self._targets.tolist(),
                positionGains=self._kp,
                velocityGains=self._kd,
                forces=self._force,
            )
        # 'lpz' and 'pd' act in `step`, every physics step, from the joints' state then

    def _servo_step(self):
        """The compliant servo laws ('lpz', 'pd'; module docstring), from the joints' state now."""
        rb = self.robot
        states = self._get_joint_states()
        q = np.array([s[0] for s in states])
        error = self._targets - q
        if rb.servo == "lpz":
            cap = rb.max_torque * np.tanh(np.abs(error) / self._limits + rb.servo_damp)
            self._motor(
                targetPositions=self._targets.tolist(),
                positionGains=self._kp,
                velocityGains=self._kd,
                forces=cap.tolist(),
            )
        else:
            qd = np.array([s[1] for s in states])
            tau = np.clip(rb.servo_kp * error - rb.servo_kd * qd, -rb.max_torque, rb.max_torque)
            self._torque(forces=tau.tolist())

    def step(self):
        """Advance physics by one dt (applying the compliant servo law and the passive knee springs
        first, when the robot has them)."""
        if self.robot.servo != "position":
            self._servo_step()
        if self.knees:
            rb = self.robot
            states = self.client.getJointStates(self.body, self.knees)
            tau = [-rb.knee_stiffness * q - rb.knee_damping * qd for q, qd, *_ in states]
            self.client.setJointMotorControlArray(self.body, self.knees, pybullet.TORQUE_CONTROL, forces=tau)
        self._step_simulation()

    def trunk_position(self):
        """Trunk centre (x, y, z) in m."""
        return self.client.getBasePositionAndOrientation(self.body)[0]

    def pose(self):
        """Trunk (x, y, z, roll, pitch, yaw)."""
        pos, orn = self.client.getBasePositionAndOrientation(self.body)
        return (*pos, *self.client.getEulerFromQuaternion(orn))

    def up_z(self):
        """World z component of the trunk's up axis (1 upright, < 0 upside down)."""
        qx, qy = self._get_base()[1][:2]
        return 1.0 - 2.0 * (qx * qx + qy * qy)  # R[2][2] of the unit quaternion

    def upside_down(self):
        return self.up_z() < 0.0

    def foot_position(self, leg, frame="trunk"):
        """Position of leg `leg`'s tibia end (the foot): in the trunk frame by default, or 'world'."""
        c = self.client
        state = c.getLinkState(self.body, self.tibias[leg], computeForwardKinematics=True)
        pos, orn = c.multiplyTransforms(state[4], state[5], [0, 0, -self.robot.tibia_length], [0, 0, 0, 1])
        if frame == "world":
            return np.array(pos)
        bpos, born = c.getBasePositionAndOrientation(self.body)
        inv_pos, inv_orn = c.invertTransform(bpos, born)
        return np.array(c.multiplyTransforms(inv_pos, inv_orn, pos, [0, 0, 0, 1])[0])

    def foot_contacts(self):
        """Per leg 0–5, 1.0 while its foot link (the tibia) touches the floor, else 0.0: a contact
        point of the last physics step between the two with a normal force > 0 (Bullet also lists
        points up to its contact threshold above the floor, which carry no force)."""
        out = np.zeros(N_LEGS)
        for point in self.client.getContactPoints(bodyA=self.body, bodyB=self.plane):
            if point[9] > 0.0 and point[3] in self._tibia_leg:
                out[self._tibia_leg[point[3]]] = 1.0
        return out

    def render(self, width=320, height=240):
        """An RGB frame (height × width × 3, uint8) from the headless renderer, following the trunk."""
        c = self.client
        target = self.trunk_position()
        view = c.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[target[0], target[1], 0.3],
            distance=2.6,
            yaw=35.0,
            pitch=-25.0,
            roll=0.0,
            upAxisIndex=2,
        )
        proj = c.computeProjectionMatrixFOV(fov=50.0, aspect=width / height, nearVal=0.05, farVal=20.0)
        img = c.getCameraImage(
            width,
            height,
            view,
            proj,
            renderer=pybullet.ER_TINY_RENDERER,
            flags=pybullet.ER_NO_SEGMENTATION_MASK,
        )
        return np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))[:, :, :3]

    def close(self):
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
