"""The frictional grasp in MuJoCo: two-finger grippers that squeeze the object (``[grasp]
model = "friction"``; docs/grasp.md).

Geometry (link-3 frame of each arm: origin at the wrist, x along the hand towards P):

- the gripper centre G is at (d, 0, 0), d = b3/2 (site ``G_L`` / ``G_R``);
- two fingers, ``{side}_finger_top`` above the object and ``{side}_finger_bottom`` below it,
  each a body on a slide joint along z at G, pressed onto the object's faces z = ±h by a
  constant force F_g (a ``<general>`` actuator whose force is its bias, -F_g on the top
  finger and +F_g on the bottom one: it ignores ctrl, so no controller can change it);
- each finger carries two spherical pads (radius r) at x = d ± s/2, s = pad_separation_m:
  four point contacts per gripper with the object's collision box, condim 3 (sliding friction
  only, no torsional or rolling friction), the pads' priority, friction, solref and solimp;
- the fingers' mass is taken out of link 3's inertial so that the hand with its fingers keeps
  the model's mass m3/3, centre P and inertia I3/3 about P (:func:`hand_inertial`).

Contacts are the only ones of the model: the pads have contype 0 and conaffinity 2, the
object's collision box contype 2 and conaffinity 0, every other geom 0 and 0. The object is
held in z by its planar joints, so the squeeze costs nothing in the plane of motion.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from controller.compiled.fast import AVAILABLE, _jit
from controller.errors import ScenarioError
from controller.grasp import grasp_problem, used_fraction
from controller.params import Scenario

__all__ = [
    "FINGERS",
    "OBJECT_HALF_THICKNESS_M",
    "gripper_centre",
    "hand_inertial",
    "gripper_xml",
    "object_contact_xml",
    "grip_actuators_xml",
    "option_attrs",
    "finger_joints",
    "settle_fingers",
    "rig_xml",
    "sensors_xml",
    "grasp_start",
    "grasp_judge",
    "GraspMonitor",
]

FINGERS: tuple[str, ...] = ("top", "bottom")
"""The two fingers of each gripper: above (+z) and below (-z) the object."""

OBJECT_HALF_THICKNESS_M = 0.015
"""Half-thickness h of the object along z (its faces z = ±h carry the pads), m."""


def _f(x: float) -> str:
    return f"{float(x):.15g}"


def gripper_centre(sc: Scenario) -> float:
    """d: the gripper centre's distance from the wrist along link 3, m (b3/2 of the plant)."""
    return 0.5 * sc.plant_system.b3


def hand_inertial(sc: Scenario) -> tuple[float, float, float]:
    """(mass kg, x of the centre m, Izz about the centre kg m²) of link 3 without its fingers.

    With m_f each finger's mass at G (x = d) and i_f = m_f s²/12 its own Izz, the hand keeps
    the welded model's m3/3 at P (x = b3) with Izz I3/3 about P:
        m_h = m3/3 - 2 m_f,  x_h = (m3/3 b3 - 2 m_f d) / m_h,
        I_h = I3/3 - m_h (x_h - b3)² - 2 (i_f + m_f (d - b3)²)   (parallel axes).

    Raises:
        ScenarioError: fingers too heavy for the hand (m_h ≤ 0 or I_h ≤ 0).
    """
    s, g = sc.plant_system, sc.grasp
    m3, b3, d = s.m3 / 3.0, s.b3, gripper_centre(sc)
    mf = g.finger_mass_kg
    i_f = mf * g.pad_separation_m**2 / 12.0
    mh = m3 - 2.0 * mf
    if mh <= 0.0:
        raise ScenarioError(
            f"[grasp] finger_mass_kg = {mf:g}: two fingers weigh more than the hand's share "
            f"m3/3 = {m3:g} kg"
        )
    xh = (m3 * b3 - 2.0 * mf * d) / mh
    ih = s.inertia3 / 3.0 - mh * (xh - b3) ** 2 - 2.0 * (i_f + mf * (d - b3) ** 2)
    if ih <= 0.0:
        raise ScenarioError(
            f"[grasp] finger_mass_kg = {mf:g}: the fingers carry more inertia about P than the "
            f"hand's share I3/3 = {s.inertia3 / 3:g} kg m²"
        )
    return mh, xh, ih


def _check(sc: Scenario) -> None:
    """controller.grasp.grasp_problem of the scenario, as a ScenarioError (a Scenario built in
    Python, not loaded: load_scenario gives the friction model its 0.1 ms [sim])."""
    problem = grasp_problem(sc.grasp, sc.plant_system.b3, sc.sim.timestep)
    if problem is not None:
        raise ScenarioError(f"{problem}; load the scenario or set sim.timestep")


def gripper_xml(side: str, sc: Scenario) -> str:
    """The gripper's site and finger bodies, to go inside link 3 of arm side ("L"/"R")."""
    _check(sc)
    g = sc.grasp
    d, a, r, h = gripper_centre(sc), 0.5 * g.pad_separation_m, g.pad_radius_m, \
        OBJECT_HALF_THICKNESS_M
    i_f = g.finger_mass_kg * g.pad_separation_m**2 / 12.0
    fri = f"{_f(g.friction)} 0.005 0.0001"
    out = [f'\n          <site name="G_{side}" pos="{_f(d)} 0 0"/>']
    for finger, sign in (("top", 1.0), ("bottom", -1.0)):
        z = sign * (h + r)  # the pad touches the face z = ±h at the finger's qpos 0
        pads = "".join(
            f'\n            <geom name="{side}_pad_{finger}_{k}" class="pad" pos="{_f(x)} 0 0" '
            f'size="{_f(r)}" friction="{fri}"/>'
            for k, x in (("a", a), ("b", -a))
        )
        out.append(f"""
          <body name="{side}_finger_{finger}" pos="{_f(d)} 0 {_f(z)}">
            <joint name="{side}_finger_{finger}" type="slide" axis="0 0 1"/>
            <inertial pos="0 0 0" mass="{_f(g.finger_mass_kg)}" diaginertia="{_f(i_f)} \
{_f(i_f)} {_f(i_f)}"/>
            <geom class="visual_finger" pos="0 0 {_f(sign * 0.5 * r)}" \
size="{_f(a + r)} {_f(r)} {_f(0.5 * r)}"/>{pads}
          </body>""")
    return "".join(out)


def object_contact_xml(sc: Scenario) -> str:
    """The object's collision box (no mass: inertiafromgeom is false), to go in its body."""
    b3, h = sc.plant_system.b3, OBJECT_HALF_THICKNESS_M
    return (f'\n      <geom name="object_contact" type="box" size="{_f(b3)} {_f(h)} {_f(h)}" '
            f'contype="2" conaffinity="0" group="3" rgba="0.2 0.55 0.3 0.3"/>')  # fmt: skip


def grip_actuators_xml(sc: Scenario) -> str:
    """The fingers' constant squeeze: force = bias = ∓F_g whatever ctrl holds."""
    fg = sc.grasp.grip_force_N
    return "\n".join(
        f'    <general name="{side}_grip_{finger}" joint="{side}_finger_{finger}" '
        f'gainprm="0" biastype="affine" biasprm="{_f(-fg if finger == "top" else fg)} 0 0"/>'
        for side in ("L", "R")
        for finger in FINGERS
    )


def option_attrs(sc: Scenario) -> str:
    """The <option> attributes of the frictional grasp (cone, impratio, noslip)."""
    g = sc.grasp
    return (f' cone="{g.cone}" impratio="{_f(g.impratio)}"'
            f' noslip_iterations="{int(g.noslip_iterations)}"')  # fmt: skip


def pad_default_xml(sc: Scenario) -> str:
    """The default class of the pads (contact settings) and of the fingers' visual plates."""
    g = sc.grasp
    sr = " ".join(_f(x) for x in g.pad_solref)
    si = " ".join(_f(x) for x in g.pad_solimp)
    return f"""
      <default class="pad">
        <geom type="sphere" contype="0" conaffinity="2" condim="3" priority="{int(g.priority)}"
              solref="{sr}" solimp="{si}" group="2" rgba="0.1 0.1 0.1 1"/>
      </default>
      <default class="visual_finger">
        <geom type="box" material="hand"/>
      </default>"""


def finger_joints() -> tuple[str, ...]:
    """The finger joints' names, in the model's qpos order within each arm."""
    return tuple(f"{side}_finger_{f}" for side in ("L", "R") for f in FINGERS)


def settle_fingers(model: mujoco.MjModel, data: mujoco.MjData, iterations: int = 60) -> float:
    """Place every finger where it is in equilibrium (its acceleration zero at rest): the
    squeeze F_g balanced by the pads' contact force, found by bisection on the finger's slide
    position with MuJoCo's own contact model (mj_forward). Returns the largest remaining
    |finger acceleration|, m/s². Leaves data forwarded at the settled state.

    Without it a run would start with the pads just touching and the grasp forming during the
    first milliseconds of the motion.
    """
    names = finger_joints()
    qa = np.array([model.joint(n).qposadr[0] for n in names])
    va = np.array([model.joint(n).dofadr[0] for n in names])
    data.qvel[va] = 0.0
    # the top finger moves down into the object (z < 0), the bottom one up
    sign = np.array([-1.0 if n.endswith("top") else 1.0 for n in names])
    lo = np.zeros(len(names))  # penetration depth, m: too shallow at lo, too deep at hi
    hi = np.full(len(names), 0.5 * OBJECT_HALF_THICKNESS_M)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        data.qpos[qa] = sign * mid
        mujoco.mj_forward(model, data)
        # acceleration towards the object: > 0 while the contact pushes back too little
        inward = sign * data.qacc[va]
        lo = np.where(inward > 0.0, mid, lo)
        hi = np.where(inward > 0.0, hi, mid)
    data.qpos[qa] = sign * 0.5 * (lo + hi)
    mujoco.mj_forward(model, data)
    return float(np.max(np.abs(data.qacc[va])))


def rig_xml(sc: Scenario, gravity: bool = False) -> str:
    """A test rig of the grasp alone: the object (its collision box, mass m3/3) on planar
    joints between two free hands, each a planar body carrying this module's gripper at its
    G, the hands' frames placed as link 3 at the wrists B = (-b3, 0) and D = (b3, 0) of an
    object at rest on the x axis. Forces and moments applied to the hands at G (their centre
    of mass) reach the object through the pads only (experiments/studies/grasp_study.py:
    the slip onset of a slowly rising internal force or moment). Gravity off by default: the
    load is then the applied one alone."""
    s, sim = sc.plant_system, sc.sim
    d = gripper_centre(sc)
    g = s.g if gravity else 0.0
    hands = []
    for side, x, quat in (("L", -s.b3, "1 0 0 0"), ("R", s.b3, "0 0 0 1")):
        hands.append(f"""
    <body name="{side}_hand" pos="{_f(x)} 0 0" quat="{quat}">
      <joint name="{side}_x" type="slide" axis="1 0 0"/>
      <joint name="{side}_y" type="slide" axis="0 1 0"/>
      <joint name="{side}_theta" type="hinge" axis="0 0 1"/>
      <inertial pos="{_f(d)} 0 0" mass="{_f(s.m3 / 3)}" diaginertia="0.001 0.001 0.001"/>\
{gripper_xml(side, sc)}
    </body>""")
    return f"""<mujoco model="grasp rig">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="{_f(sim.timestep)}" integrator="{sim.integrator}" gravity="0 {_f(-g)} 0"
          solver="Newton" tolerance="{_f(sim.tolerance)}" iterations="{int(sim.iterations)}"\
{option_attrs(sc)}/>
  <default>
    <geom contype="0" conaffinity="0"/>{pad_default_xml(sc)}
  </default>
  <asset><material name="hand" rgba="0.85 0.6 0.2 1"/></asset>
  <worldbody>{"".join(hands)}
    <body name="object">
      <joint name="obj_x" type="slide" axis="1 0 0"/>
      <joint name="obj_y" type="slide" axis="0 1 0"/>
      <joint name="obj_theta" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{_f(s.m3 / 3)}" diaginertia="{_f(s.inertia3 / 3)} \
{_f(s.inertia3 / 3)} {_f(s.inertia3 / 3)}"/>{object_contact_xml(sc)}
    </body>
  </worldbody>
  <actuator>
{grip_actuators_xml(sc)}
  </actuator>
</mujoco>
"""


def sensors_xml() -> str:
    """The grasp's sensors (read by :class:`GraspMonitor` from the step's own forward pass):
    per finger the net contact force of its pads on the object (``contact``, reduce
    netforce: count, world force, torque about the force-weighted centroid, centroid), and
    the positions and x axes of the gripper centres G and of the object frame."""
    out = [
        f'    <contact name="{side}_finger_{f}_contact" subtree1="{side}_finger_{f}" '
        f'geom2="object_contact" data="found force torque pos" reduce="netforce"/>'
        for side in ("L", "R") for f in FINGERS
    ]
    for side in ("L", "R"):
        out.append(f'    <framepos name="G_{side}_pos" objtype="site" objname="G_{side}"/>')
        out.append(f'    <framexaxis name="G_{side}_xaxis" objtype="site" objname="G_{side}"/>')
    out.append('    <framepos name="object_pos" objtype="xbody" objname="object"/>')
    out.append('    <framexaxis name="object_xaxis" objtype="xbody" objname="object"/>')
    return "\n".join(out)


# -- the per-step judge of the grasp ------------------------------------------------------------
C_SLIP, C_DISP, C_ROT, C_MARGIN, C_FX, C_FY, C_M, C_N, C_FOUND = range(9)
"""Columns of the monitor's current values per gripper (row 0: L, row 1: R): pad slip m,
displacement of G over the object m, relative rotation rad, margin, transmitted force in the
gripper's axes N, moment about G N m, normal force N (both fingers), the fewer contacts of
its two fingers."""
P_SLIP, P_DISP, P_ROT, P_MARGIN, P_FORCE, P_MOMENT, P_ONSET, P_DROP, P_LOST, P_OFF, P_LAST = \
    range(11)
"""Columns of the monitor's peaks per gripper: max slip, max displacement, max rotation,
min margin, max |F|, max |M|, slip onset time s (NaN: none), drop time s (NaN: none), the
time a finger lost its last contact (NaN: every finger touches), the number of judged states
with a finger off the object, the time of the last judged state."""
DROP_CONTACT_S = 0.005
"""A finger that has touched nothing for this long has let go, s: a squeezed finger that
bounces off for a step or two under a sliding load comes back within a millisecond (50 N on
10 g), so a shorter loss is not a drop."""
DROP_CONTACT, DROP_SLID = 1, 2
"""Why a gripper dropped the object: a finger lost every contact, or the pads slid further
than [grasp] drop_slip_m."""


def _frame(sens, adr_pos, adr_x):
    return sens[adr_pos], sens[adr_pos + 1], math.atan2(sens[adr_x + 1], sens[adr_x])


def _in_object(gx, gy, phi, px, py, th, sgn, a):
    x = gx + sgn * a * math.cos(phi) - px
    y = gy + sgn * a * math.sin(phi) - py
    return math.cos(th) * x + math.sin(th) * y, -math.sin(th) * x + math.cos(th) * y


def grasp_start(sens, adr, par, start) -> None:
    """The start of the slip: per gripper j, start[j] = (pad +a in the object frame (u, v),
    pad -a (u, v), G (u, v), φ - θb), from the sensors of the initial forward pass."""
    a = par[0]
    px, py, th = _frame(sens, adr[8], adr[9])
    for j in range(2):
        gx, gy, phi = _frame(sens, adr[4 + 2 * j], adr[5 + 2 * j])
        start[j, 0], start[j, 1] = _in_object(gx, gy, phi, px, py, th, 1.0, a)
        start[j, 2], start[j, 3] = _in_object(gx, gy, phi, px, py, th, -1.0, a)
        start[j, 4], start[j, 5] = _in_object(gx, gy, phi, px, py, th, 0.0, a)
        start[j, 6] = phi - th


def grasp_judge(t, sens, adr, par, start, cur, peak, reason) -> int:
    """Judge both grippers at one forward pass (the state at time t, s): slip, transmitted
    wrench, margin (controller.grasp.used_fraction), the peaks, the slip onset and the drop.
    adr: sensordata addresses of the four fingers' contact sensors (L top, L bottom, R top,
    R bottom), G_L pos, G_L x axis, G_R pos, G_R x axis, object pos, object x axis; par: (a,
    μ, slip tolerance, drop slip, contact-loss time). Returns 1 if a gripper has dropped the
    object (now or before), else 0. Idempotent: the same state judged twice changes nothing."""
    a, mu, tol, drop = par[0], par[1], par[2], par[3]
    px, py, th = _frame(sens, adr[8], adr[9])
    dropped = 0
    for j in range(2):
        gx, gy, phi = _frame(sens, adr[4 + 2 * j], adr[5 + 2 * j])
        up, vp = _in_object(gx, gy, phi, px, py, th, 1.0, a)
        um, vm = _in_object(gx, gy, phi, px, py, th, -1.0, a)
        ug, vg = _in_object(gx, gy, phi, px, py, th, 0.0, a)
        slip = max(math.hypot(up - start[j, 0], vp - start[j, 1]),
                   math.hypot(um - start[j, 2], vm - start[j, 3]))  # fmt: skip
        rel = phi - th - start[j, 6]
        rot = abs(math.atan2(math.sin(rel), math.cos(rel)))
        fx = fy = m = n = 0.0
        found = 1e9
        for k in range(2):
            s0 = adr[2 * j + k]
            found = min(found, sens[s0])
            cfx, cfy = sens[s0 + 1], sens[s0 + 2]
            fx += cfx
            fy += cfy
            n += abs(sens[s0 + 3])
            m += sens[s0 + 6] + (sens[s0 + 7] - gx) * cfy - (sens[s0 + 8] - gy) * cfx
        c, s_ = math.cos(phi), math.sin(phi)
        fxg, fyg = c * fx + s_ * fy, -s_ * fx + c * fy
        # with a finger off the object (MuJoCo's convex contacts lift a sliding pad at about
        # μ |v_t|, docs/grasp.md) the margin is undefined: NaN, and the state is counted
        margin = 1.0 - used_fraction(fxg, fyg, m, n, mu, a) if found >= 0.5 else math.nan
        cur[j, C_SLIP], cur[j, C_DISP], cur[j, C_ROT] = slip, math.hypot(ug - start[j, 4],
                                                                         vg - start[j, 5]), rot
        cur[j, C_MARGIN], cur[j, C_FX], cur[j, C_FY], cur[j, C_M] = margin, fxg, fyg, m
        cur[j, C_N], cur[j, C_FOUND] = n, found
        peak[j, P_SLIP] = max(peak[j, P_SLIP], slip)
        peak[j, P_DISP] = max(peak[j, P_DISP], cur[j, C_DISP])
        peak[j, P_ROT] = max(peak[j, P_ROT], rot)
        if margin == margin:
            peak[j, P_MARGIN] = min(peak[j, P_MARGIN], margin)
        if t > peak[j, P_LAST]:  # a new state (the same state may be judged twice)
            peak[j, P_LAST] = t
            if found < 0.5:
                peak[j, P_OFF] += 1.0
        peak[j, P_FORCE] = max(peak[j, P_FORCE], math.hypot(fx, fy))
        peak[j, P_MOMENT] = max(peak[j, P_MOMENT], abs(m))
        if slip > tol and not peak[j, P_ONSET] <= t:
            peak[j, P_ONSET] = t
        if found < 0.5:
            if not peak[j, P_LOST] <= t:
                peak[j, P_LOST] = t
        else:
            peak[j, P_LOST] = math.nan
        if not peak[j, P_DROP] <= t:
            if found < 0.5 and t - peak[j, P_LOST] >= par[4]:
                peak[j, P_DROP], reason[j] = t, DROP_CONTACT
            elif slip > drop:
                peak[j, P_DROP], reason[j] = t, DROP_SLID
        if peak[j, P_DROP] == peak[j, P_DROP]:
            dropped = 1
    return dropped


if AVAILABLE:
    used_fraction = _jit(used_fraction)
    _frame = _jit(_frame)
    _in_object = _jit(_in_object)
    grasp_start = _jit(grasp_start)
    grasp_judge = _jit(grasp_judge)

GRIPPERS: tuple[str, ...] = ("L", "R")


def loop_arrays(monitor: GraspMonitor | None, dt: float) -> tuple[np.ndarray, ...]:
    """grasp_judge's arrays for a compiled whole-run loop (experiments/sim/native_loop.py,
    experiments/plugins/c_native.py): the monitor's own (judged and recorded in place: adr,
    par, start, cur, peak, reason, rows) and the time step; without a frictional grasp
    (None) arrays of the same types, so that one compiled loop serves both grasps."""
    if monitor is not None:
        m = monitor
        return (m.adr, m.par, m.start_, m.cur, m.peak, m.reason, m.rows,
                np.array([float(dt)]))  # fmt: skip
    return (np.zeros(10, dtype=np.int64), np.zeros(5), np.zeros((2, 7)), np.zeros((2, 9)),
            np.zeros((2, 11)), np.zeros(2, dtype=np.int64), np.zeros((1, 2, 9)),
            np.zeros(1))  # fmt: skip


class GraspMonitor:
    """The frictional grasp judged at every forward pass of a run (:func:`grasp_judge`),
    with the samples of its current values for the recordings.

    Use: ``start(data)`` after the initial forward; ``judge(t, data)`` after every step (the
    sensors of the state the step started from, at time t) and at the final state;
    ``record()`` at a sample (after :meth:`judge` of its state); then :meth:`columns`,
    :meth:`summary` and :attr:`error`.
    """

    def __init__(self, model: mujoco.MjModel, scenario: Scenario, n_samples: int):
        g = scenario.grasp
        names = [f"{s}_finger_{f}_contact" for s in GRIPPERS for f in FINGERS]
        names += [f"G_{s}_{k}" for s in GRIPPERS for k in ("pos", "xaxis")]
        names += ["object_pos", "object_xaxis"]
        self.adr = np.array([int(model.sensor(n).adr[0]) for n in names], dtype=np.int64)
        a = 0.5 * g.pad_separation_m
        drop = a if g.drop_slip_m is None else g.drop_slip_m
        self.par = np.array([a, g.friction, g.slip_tolerance_m, drop, DROP_CONTACT_S])
        self.grasp = g
        self.system = scenario.plant_system
        self.start_ = np.zeros((2, 7))
        self.cur = np.zeros((2, 9))
        self.peak = np.zeros((2, 11))
        self.peak[:, P_LAST] = -np.inf
        self.dt = float(model.opt.timestep)
        self.peak[:, P_MARGIN] = np.inf
        self.peak[:, P_ONSET] = np.nan
        self.peak[:, P_DROP] = np.nan
        self.peak[:, P_LOST] = np.nan
        self.reason = np.zeros(2, dtype=np.int64)
        self.rows = np.full((n_samples, 2, 9), np.nan)
        self.n = 0
        self.dropped = 0

    def start(self, data: mujoco.MjData) -> None:
        grasp_start(data.sensordata, self.adr, self.par, self.start_)

    def judge(self, t: float, data: mujoco.MjData) -> int:
        self.dropped = grasp_judge(t, data.sensordata, self.adr, self.par, self.start_,
                                   self.cur, self.peak, self.reason)  # fmt: skip
        return self.dropped

    def record(self) -> None:
        if self.n < len(self.rows):
            self.rows[self.n] = self.cur
            self.n += 1

    @property
    def error(self) -> str | None:
        """The run's error when a gripper dropped the object (the first), else None."""
        if not self.dropped:
            return None
        j = int(np.nanargmin(self.peak[:, P_DROP]))
        t = float(self.peak[j, P_DROP])
        if self.reason[j] == DROP_CONTACT:
            why = (f"a finger lost contact with the object for {1e3 * DROP_CONTACT_S:g} ms")
        else:
            why = (f"its pads slid {1e3 * self.peak[j, P_SLIP]:.1f} mm over the object "
                   f"(drop at {1e3 * self.par[3]:.1f} mm, [grasp] drop_slip_m)")
        return f"the {GRIPPERS[j]} gripper dropped the object at t = {t:.4f} s: {why}"

    def columns(self, n: int) -> dict[str, np.ndarray]:
        """The recorded columns of n samples (each per gripper L, R)."""
        r = self.rows[:n]
        out: dict[str, np.ndarray] = {}
        for j, side in enumerate(GRIPPERS):
            out[f"grasp_slip_{side}_m"] = r[:, j, C_SLIP].copy()
            out[f"grasp_disp_{side}_m"] = r[:, j, C_DISP].copy()
            out[f"grasp_rot_{side}_rad"] = r[:, j, C_ROT].copy()
            out[f"grasp_margin_{side}"] = r[:, j, C_MARGIN].copy()
            out[f"grasp_force_{side}_N"] = np.hypot(r[:, j, C_FX], r[:, j, C_FY])
            out[f"grasp_moment_{side}_Nm"] = r[:, j, C_M].copy()
            out[f"grasp_normal_{side}_N"] = r[:, j, C_N].copy()
            out[f"grasp_contacts_{side}"] = r[:, j, C_FOUND].copy()
        return out

    def summary(self) -> dict[str, object]:
        """The summary's grasp keys, from every judged state."""
        from controller.grasp import force_capacity, moment_capacity

        g, p = self.grasp, self.peak
        onset = [float(x) for x in p[:, P_ONSET]]
        drop = [float(x) for x in p[:, P_DROP]]

        def first(ts):
            ok = [(t, GRIPPERS[j]) for j, t in enumerate(ts) if t == t]
            return min(ok) if ok else (None, None)

        t_slip, who_slip = first(onset)
        t_drop, who_drop = first(drop)
        out: dict[str, object] = {
            "grasp_model": "friction",
            "grasp_force_capacity_N": force_capacity(g.grip_force_N, g.friction),
            "grasp_moment_capacity_Nm": moment_capacity(g.grip_force_N, g.friction,
                                                        g.pad_separation_m),
            "max_slip_m": float(p[:, P_SLIP].max()),
            "max_slip_rot_rad": float(p[:, P_ROT].max()),
            "min_grasp_margin": _finite(p[:, P_MARGIN].min()),
            "grasp_contact_lost_s": float(p[:, P_OFF].max()) * self.dt,
            "slipped": t_slip is not None,
            "slip_onset_s": t_slip,
            "slip_gripper": who_slip,
            "dropped": t_drop is not None,
            "drop_s": t_drop,
            "drop_gripper": who_drop,
        }
        for j, side in enumerate(GRIPPERS):
            out[f"max_slip_{side}_m"] = float(p[j, P_SLIP])
            out[f"max_slip_disp_{side}_m"] = float(p[j, P_DISP])
            out[f"max_slip_rot_{side}_rad"] = float(p[j, P_ROT])
            out[f"min_grasp_margin_{side}"] = _finite(p[j, P_MARGIN])
            out[f"max_grasp_force_{side}_N"] = float(p[j, P_FORCE])
            out[f"max_grasp_moment_{side}_Nm"] = float(p[j, P_MOMENT])
            out[f"grasp_contact_lost_{side}_s"] = float(p[j, P_OFF]) * self.dt
        return out


def _finite(x: float) -> float | None:
    """x, or None where no state had both fingers on the object (no margin)."""
    return float(x) if np.isfinite(x) else None


def add_grasp(result, monitor: GraspMonitor, n: int) -> None:
    """A MuJoCo run's result with the frictional grasp: its columns and summary keys, the
    drop as the run's error (also at the final state), and no weld keys (there are no welds:
    the weld monitor's "violation" would be the slip at P)."""
    result.extra.update(monitor.columns(n))
    for k in ("weld_pos_m", "weld_rot_rad"):
        result.extra.pop(k, None)
    result.extra_summary.update(monitor.summary())
    for k in ("max_weld_violation_m", "max_weld_violation_rad"):
        result.peaks[k] = None
    if monitor.error is not None and result.error is None:
        object.__setattr__(result, "error", monitor.error)
        object.__setattr__(result, "completed", False)
