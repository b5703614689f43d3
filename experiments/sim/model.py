"""MuJoCo model of the paper's closed chain: two planar 3R arms welded to one object.

The MJCF is generated from a :class:`controller.params.Scenario` by filling an XML template (so
the checked-in ``mjcf/two_arm_3r.xml`` keeps its comments), and ``build_spec`` parses it into a
:class:`mujoco.MjSpec`. Conventions (paper, sections 4-5; ``mjcf/README.md`` derives every number):

- vertical x-y plane, gravity (0, -g, 0), every hinge about +z, contacts disabled;
- qpos = [θ1L θ2L θ3L θ1R θ2R θ3R x_p y_p θb], exactly the analytic q (controller.kinematics);
- links 1, 2 are point masses m1, m2 at b1, b2 from their joints (Izz = ``POINT_MASS_INERTIA``);
- link3L, link3R and the object, welded at P, each carry m3/3 at P with an isotropic inertia
  I3/3, so the welded group has mass m3, centre at P and Izz = I3 about P;
- link3L's frame has the object's orientation (θ123L = θb); link3R points from D to P
  (θ123R = θb + π), so its hand site P_R is rotated by π about z to match the object's frame.

Run ``python -m experiments.sim.model`` to regenerate ``mjcf/two_arm_3r.xml`` from the defaults.
"""

from __future__ import annotations

import argparse
import threading
from contextlib import contextmanager
from pathlib import Path

import mujoco
import numpy as np
import numpy.typing as npt

from controller.errors import ScenarioError
from controller.kinematics import object_to_joints
from controller.params import JOINTS, Scenario, SimParams
from experiments.sim import gripper as gripper_mod

__all__ = [
    "PAPER_MODEL_PATH",
    "SCENE_PATH",
    "POINT_MASS_INERTIA",
    "MEASURED_SIM",
    "QPOS_NAMES",
    "WELDS",
    "to_xml",
    "build_spec",
    "build_model",
    "build_scene",
    "scene_xml",
    "home_state",
    "set_state",
    "start_state",
    "weld_violation",
    "write_paper_model",
]

MJCF_DIR = Path(__file__).resolve().parents[2] / "mjcf"
PAPER_MODEL_PATH = MJCF_DIR / "two_arm_3r.xml"
"""The paper model generated from the default Scenario (checked in)."""
SCENE_PATH = MJCF_DIR / "scene.xml"
"""The paper model plus light, camera and floor visuals."""

POINT_MASS_INERTIA = 1e-12
"""Inertia of the point-mass links 1, 2 about their COM, kg m² (MuJoCo needs it > 0). Relative to
the smallest paper term m2 b2² = 4e-3 kg m² it is 2.5e-10 (see mjcf/README.md)."""

MEASURED_SIM = SimParams(
    timestep=0.00025,
    integrator="RK4",
    solref=(0.0005, 1.0),
    solimp=(0.9999, 0.9999, 0.001),
    tolerance=1e-10,
    iterations=100,
)
"""The settings chosen by ``experiments/weld_study.py`` (table in mjcf/README.md): the weld
violation stays below 4e-7 m / rad in a 1 s passive fall (joint rates up to 75 rad/s) and
below 1e-7 over the 10 s paper motion. ``controller.params.SimParams`` should default to these."""

QPOS_NAMES: tuple[str, ...] = JOINTS + ("obj_x", "obj_y", "obj_theta")
"""Joint names in qpos order, the order of the analytic q."""

WELDS: tuple[tuple[str, str], ...] = (("P_L", "P"), ("P_R", "P"))
"""(hand site, object site) of the two welds, left then right."""

_INTEGRATORS = {"rk4": "RK4", "euler": "Euler", "implicit": "implicit",
                "implicitfast": "implicitfast", "discrete": "discrete"}  # fmt: skip


def _f(x: float) -> str:
    """A float with 15 significant digits: clean text (0.2, not 0.19999999999999998, for
    m3/3), within 1e-15 relative of the number (far below any tolerance of the testbed)."""
    x = float(x)
    return f"{x:.15g}" if np.isfinite(x) else repr(x)


def _v(xs: npt.ArrayLike, exact: bool = False) -> str:
    """Numbers separated by spaces; exact: shortest round-trip text (the keyframe's state,
    which must close the chain to the last bit)."""
    return " ".join(repr(float(x)) if exact else _f(x) for x in np.ravel(xs))


def _friction(sc: Scenario) -> bool:
    """The scenario holds the object by friction ([grasp] model = "friction")."""
    return sc.grasp.model == "friction"


def _joint(name: str, sc: Scenario) -> str:
    """<joint> of one hinge with the plant's damping, frictionloss and armature (when set)."""
    i = JOINTS.index(name)
    attrs = "".join(
        f' {key}="{_f(v)}"'
        for key in ("damping", "frictionloss", "armature")
        if (v := getattr(sc.plant, key)[i]) != 0.0
    )
    return f'<joint name="{name}"{attrs}/>'


def _arm(side: str, base_x: float, sc: Scenario) -> str:
    """XML of one arm (bodies link1 -> link2 -> link3), indented for <worldbody>."""
    s = sc.plant_system
    wrist = "B" if side == "L" else "D"
    # link3R runs from D to P along its x axis, opposite to the object's x axis: P_R is turned
    # by π about z (quat w=0, z=1) so that its frame coincides with the object's frame at P.
    hand_quat = "" if side == "L" else ' quat="0 0 0 1"'
    tiny = _v([POINT_MASS_INERTIA] * 3)
    i3 = _v([s.inertia3 / 3] * 3)
    inertial = f'<inertial pos="{_f(s.b3)} 0 0" mass="{_f(s.m3 / 3)}" diaginertia="{i3}"/>'
    gripper = ""
    if _friction(sc):  # the fingers' mass comes out of the hand's (experiments/sim/gripper.py)
        mh, xh, ih = gripper_mod.hand_inertial(sc)
        inertial = (f'<inertial pos="{_f(xh)} 0 0" mass="{_f(mh)}" '
                    f'diaginertia="{_v([ih] * 3)}"/>')  # fmt: skip
        gripper = gripper_mod.gripper_xml(side, sc)
    return f"""
    <geom name="{side}_base" class="visual_base" pos="{_f(base_x)} 0 -0.03"/>
    <body name="{side}_link1" pos="{_f(base_x)} 0 0" childclass="two_arm_3r">
      {_joint(side + "1", sc)}
      <inertial pos="{_f(s.b1)} 0 0" mass="{_f(s.m1)}" diaginertia="{tiny}"/>
      <geom class="visual_joint"/>
      <geom class="visual_link" fromto="0 0 0 {_f(s.a1)} 0 0"/>
      <geom class="visual_mass" pos="{_f(s.b1)} 0 0"/>
      <body name="{side}_link2" pos="{_f(s.a1)} 0 0">
        {_joint(side + "2", sc)}
        <site name="{side}_elbow"/>
        <inertial pos="{_f(s.b2)} 0 0" mass="{_f(s.m2)}" diaginertia="{tiny}"/>
        <geom class="visual_joint"/>
        <geom class="visual_link" fromto="0 0 0 {_f(s.a2)} 0 0"/>
        <geom class="visual_mass" pos="{_f(s.b2)} 0 0"/>
        <body name="{side}_link3" pos="{_f(s.a2)} 0 0">
          {_joint(side + "3", sc)}
          <site name="{wrist}"/>
          <site name="P_{side}" pos="{_f(s.b3)} 0 0"{hand_quat}/>
          {inertial}
          <geom class="visual_wrist"/>
          <geom class="visual_hand" fromto="0 0 0 {_f(s.b3)} 0 0"/>{gripper}
        </body>
      </body>
    </body>"""


def _equality(sim: SimParams, welds: str) -> str:
    """The <equality> section of the welded grasp."""
    return f"""
  <equality>
    <!-- Rigid grasps: each hand frame welded to the object frame at P.
         solref: timeconst {_f(sim.solref[0])} s = {sim.solref[0] / sim.timestep:g} timestep \
(refsafe floor: 2 timestep), dampratio {_f(sim.solref[1])}.
         solimp: dmin = dmax = {_f(sim.solimp[1])} (MuJoCo's maximum is 0.9999) at any violation.
         The steady violation is R f / k with R = (1 - d) / d diagApprox and k ~ 1 / timeconst^2,
         so d is as close to 1 and k as large as RK4 keeps accurate: measured in
         experiments/studies/weld_study.py, table in mjcf/README.md. -->
{welds}
  </equality>
"""


def to_xml(scenario: Scenario | None = None) -> str:
    """The MJCF text of a scenario's model (system, actuation set, simulation settings).

    Raises:
        ScenarioError: unknown integrator or actuated joint, or a duplicate actuated joint.
    """
    sc = Scenario() if scenario is None else scenario
    s, sim, actuated = sc.plant_system, sc.sim, tuple(sc.control.actuated)
    integrator = _INTEGRATORS.get(str(sim.integrator).lower())
    if integrator is None:
        raise ScenarioError(f"unknown integrator {sim.integrator!r}; one of {sorted(_INTEGRATORS)}")
    bad = [j for j in actuated if j not in JOINTS]
    if bad or len(set(actuated)) != len(actuated):
        raise ScenarioError(f"actuated joints {actuated!r}: each once, from {JOINTS}")
    # Keyframe: the planned start pose and velocity, joints by closed-form inverse kinematics.
    tr = sc.trajectory
    q, qd, _ = object_to_joints(s, tr.start, tr.velocity, None, tr.elbows)
    from controller.realtime.clock import motor_limits

    limits = dict(zip(JOINTS, motor_limits(sc, JOINTS), strict=True))
    motors = "\n".join(
        f'    <motor name="{j}" joint="{j}" class="two_arm_3r"'
        + (f' ctrllimited="true" ctrlrange="{_f(-limits[j])} {_f(limits[j])}"'
           f' forcelimited="true" forcerange="{_f(-limits[j])} {_f(limits[j])}"'
           if np.isfinite(limits[j]) else "")  # fmt: skip
        + "/>"
        for j in JOINTS
        if j in actuated
    )
    sensors = "\n".join(
        f'    <{kind} name="{site}_{kind}" site="{site}"/>'
        for site in ("B", "D")
        for kind in ("force", "torque")
    ) + "\n" + "\n".join(
        f'    <framexaxis name="{site}_xaxis" objtype="site" objname="{site}"/>'
        for site in ("B", "D")
    ) + "\n" + "\n".join(
        f'    <framepos name="{j}_pos" objtype="xbody" objname="{j[0]}_link{j[1]}"/>'
        for j in JOINTS
    )
    if _friction(sc):
        sensors += "\n" + gripper_mod.sensors_xml()
    welds = "\n".join(
        f'    <weld name="weld_{hand[-1]}" site1="{hand}" site2="{obj}" '
        f'solref="{_v(sim.solref)}" solimp="{_v(sim.solimp)}"/>'
        for hand, obj in WELDS
    )
    friction = _friction(sc)
    equality = _equality(sim, welds) if not friction else (
        "\n  <!-- No welds: the grippers hold the object by friction "
        "(experiments/sim/gripper.py). -->\n")
    flag = "" if friction else '\n    <flag contact="disable"/>'
    option_extra = gripper_mod.option_attrs(sc) if friction else ""
    pad_defaults = gripper_mod.pad_default_xml(sc) if friction else ""
    object_contact = gripper_mod.object_contact_xml(sc) if friction else ""
    grips = ("\n    <!-- The fingers' squeeze (no controller sets it). -->\n"
             + gripper_mod.grip_actuators_xml(sc)) if friction else ""
    if friction:  # the fingers' slide joints (0: the pads touch; runs settle them first)
        key_q, key_dq = (" ".join([*map(repr, map(float, x[:3])), "0", "0",
                                   *map(repr, map(float, x[3:6])), "0", "0",
                                   *map(repr, map(float, x[6:]))]) for x in (q, qd))
    else:
        key_q, key_dq = _v(q, exact=True), _v(qd, exact=True)
    return f"""<!-- Generated by experiments/sim/model.py from controller.params; do not edit.
     Derivation of every value: mjcf/README.md. -->
<mujoco model="two_arm_3r">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <option timestep="{_f(sim.timestep)}" integrator="{integrator}" gravity="0 {_f(-s.g)} 0"
          solver="Newton" tolerance="{_f(sim.tolerance)}" iterations="{int(sim.iterations)}"\
{option_extra}>{flag}
  </option>

  <asset>
    <!-- Visual only: every geom is in group 2 with contype = conaffinity = 0 and carries no
         mass (inertiafromgeom="false"); the inertia is in the <inertial> elements. -->
    <material name="link" rgba="0.35 0.45 0.75 1" specular="0.3" shininess="0.4"/>
    <material name="hand" rgba="0.85 0.6 0.2 1" specular="0.3" shininess="0.4"/>
    <material name="object" rgba="0.2 0.55 0.3 1" specular="0.2" shininess="0.3"/>
    <material name="joint" rgba="0.2 0.2 0.22 1" specular="0.5" shininess="0.6"/>
    <material name="base" rgba="0.55 0.55 0.58 1"/>
    <material name="mass" rgba="0.15 0.25 0.5 1"/>
  </asset>

  <default>
    <default class="two_arm_3r">
      <joint type="hinge" axis="0 0 1" damping="0" armature="0" frictionloss="0"/>
      <motor gear="1" ctrllimited="false"/>
      <site size="0.008" group="4" rgba="0.9 0.2 0.2 1"/>
      <geom contype="0" conaffinity="0" group="2"/>
      <default class="visual_link">
        <geom type="capsule" size="0.01" material="link"/>
      </default>
      <default class="visual_hand">
        <geom type="capsule" size="0.008" material="hand"/>
      </default>
      <default class="visual_object">
        <geom type="box" material="object"/>
      </default>
      <default class="visual_joint">
        <geom type="cylinder" size="0.016 0.018" material="joint"/>
      </default>
      <default class="visual_wrist">
        <geom type="sphere" size="0.02" material="hand"/>
      </default>
      <default class="visual_mass">
        <geom type="sphere" size="0.013" material="mass"/>
      </default>
      <default class="visual_base">
        <geom type="cylinder" size="0.045 0.008" material="base"/>
      </default>
      <default class="object_slide">
        <joint type="slide"/>
      </default>{pad_defaults}
    </default>
  </default>

  <worldbody>
    <!-- base plates behind the two shoulders (visual) -->{_arm("L", 0.0, sc)}{_arm("R", s.a0, sc)}
    <body name="object" childclass="two_arm_3r">
      <joint name="obj_x" class="object_slide" axis="1 0 0"/>
      <joint name="obj_y" class="object_slide" axis="0 1 0"/>
      <joint name="obj_theta"/>
      <site name="P"/>
      <inertial pos="0 0 0" mass="{_f(s.m3 / 3)}" diaginertia="{_v([s.inertia3 / 3] * 3)}"/>
      <geom class="visual_object" size="{_f(s.b3)} 0.015 0.015"/>{object_contact}
    </body>
  </worldbody>
{equality}
  <actuator>
    <!-- Torque motors on the actuated joints only: ctrl = joint torque in N m (clamped to
         ctrlrange where [plant] torque_limit saturates them). -->
{motors}{grips}
  </actuator>

  <sensor>
    <!-- Wrench of link 2 on link 3 at the wrists, in the wrist site frames (link 3 axes);
         the wrist frames' x axes and the joint positions of the same forward pass (the judge
         of a user controller reads them together, experiments/sim/contract_run.py). -->
{sensors}
  </sensor>

  <keyframe>
    <!-- Paper start: pose {_v(tr.start)}, velocity {_v(tr.velocity)}, elbows {_v(tr.elbows)}. -->
    <key name="home" qpos="{key_q}"
         qvel="{key_dq}"/>
  </keyframe>
</mujoco>
"""


SCENE_SIZE = (1280, 720)
"""Largest offscreen image of the scene (width, height), px: <visual><global offwidth>."""


def scene_bounds(scenario: Scenario, margin: float = 0.08) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1), m: every joint and both bases along the planned motion, plus a
    margin: what the scene's fixed camera frames."""
    from controller.kinematics import joint_positions
    from controller.trajectory import PlannedMotion

    plan = PlannedMotion(scenario.system, scenario.trajectory)
    q = plan.joints(plan.times(min(0.05, scenario.trajectory.duration)))[0]
    pts = np.concatenate([v.reshape(-1, 2) for v in joint_positions(scenario.system, q).values()])
    x0, y0 = pts.min(axis=0) - margin
    x1, y1 = pts.max(axis=0) + margin
    return float(x0), float(x1), float(y0), float(y1)


def camera_pose(bounds: tuple[float, float, float, float], fovy: float = 40.0):
    """(centre x, centre y, distance) of a camera looking along -z that frames bounds
    (x0, x1, y0, y1) at the aspect of SCENE_SIZE, m."""
    x0, x1, y0, y1 = bounds
    half_h = max(0.5 * (y1 - y0), 0.5 * (x1 - x0) * SCENE_SIZE[1] / SCENE_SIZE[0])
    return 0.5 * (x0 + x1), 0.5 * (y0 + y1), half_h / np.tan(np.radians(fovy / 2))


def scene_xml(scenario: Scenario | None = None, model_file: str = "two_arm_3r.xml") -> str:
    """The scene: the model (included from model_file) plus light, backdrop, floor, a fixed
    camera "front" framing the planned motion at 16:9, and the ghost of the planned object
    pose (mocap body "object_planned": no joints, no mass, no collision; its pose is set by
    the video writer)."""
    sc = Scenario() if scenario is None else scenario
    x0, x1, y0, y1 = scene_bounds(sc)
    fovy = 40.0
    cx, cy, dist = camera_pose((x0, x1, y0, y1), fovy)
    half_h = dist * np.tan(np.radians(fovy / 2))
    b3 = sc.system.b3
    floor_y = -(sc.system.a1 + sc.system.a2) - 0.05
    w, h = SCENE_SIZE
    return f"""<!-- Generated by experiments/sim/model.py (scene_xml); do not edit by hand.
     The paper model with visuals only: light, a fixed camera framing the planned motion, a
     backdrop and a floor that nothing touches (contacts are disabled in the model and these
     geoms have contype = conaffinity = 0), and the ghost of the planned object pose. -->
<mujoco model="two_arm_3r scene">
  <include file="{model_file}"/>

  <statistic center="{_f(cx)} {_f(cy)} 0" extent="{_f(2 * half_h)}"/>

  <visual>
    <headlight diffuse="0.45 0.45 0.45" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="-90" elevation="0" offwidth="{w}" offheight="{h}"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512"
             height="3072"/>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="5 5"/>
    <material name="ghost" rgba="0.55 0.55 0.6 0.35"/>
  </asset>

  <worldbody>
    <light pos="{_f(cx)} {_f(cy + 0.3)} 1.5" dir="0 -0.2 -1" directional="true"
           diffuse="0.45 0.45 0.45" castshadow="false"/>
    <!-- Floor below every reachable pose (a1 + a2 below the bases): a plane whose normal is
         +y (gravity is -y). -->
    <geom name="floor" type="plane" size="2 0.4 0.05" pos="{_f(cx)} {_f(floor_y)} 0"
          zaxis="0 1 0" material="grid" contype="0" conaffinity="0" group="2"/>
    <!-- Backdrop behind the plane of motion. -->
    <geom name="backdrop" type="plane" size="2 2 0.05" pos="{_f(cx)} {_f(cy)} -0.1"
          rgba="0.92 0.92 0.92 1" contype="0" conaffinity="0" group="2"/>
    <camera name="front" pos="{_f(cx)} {_f(cy)} {_f(dist)}" xyaxes="1 0 0 0 1 0" fovy="{fovy}"
            mode="fixed"/>
    <!-- The object at its planned pose (x_p*, y_p*, θb*), drawn as a ghost. -->
    <body name="object_planned" mocap="true">
      <geom name="object_planned" type="box" size="{_f(b3)} 0.015 0.015" material="ghost"
            contype="0" conaffinity="0" group="2"/>
    </body>
  </worldbody>
</mujoco>
"""


def build_scene(scenario: Scenario | None = None) -> mujoco.MjModel:
    """The compiled scene of a scenario's model (for rendering; never for simulation)."""
    xml = to_xml(scenario)
    return mujoco.MjModel.from_xml_string(scene_xml(scenario), {"two_arm_3r.xml": xml.encode()})


def build_spec(scenario: Scenario | None = None) -> mujoco.MjSpec:
    """The scenario's model as an editable :class:`mujoco.MjSpec`."""
    return mujoco.MjSpec.from_string(to_xml(scenario))


class SharedRunLock:
    """A lock with an exclusive side (``with lock:``, ``acquire``/``release``, as a
    threading.Lock) and a shared side (:meth:`shared`).

    Exclusive: a run owns MuJoCo's process-global hooks (a Python control callback, its
    warning handler). Shared: a model compiling (:func:`build_model`; the compiler calls the
    installed hooks) and the compiled loops of experiments/sim/native_loop.py, which all use
    the one native control callback (it finds each run's context by its mjData,
    controller/compiled/native.py) and one warning hook that files each warning under the
    thread that raised it; any number of them step at once, none while an exclusive holder
    does. Waiting exclusive holders go first (no starvation by a stream of shared ones)."""

    def __init__(self) -> None:
        self._cond = threading.Condition(threading.Lock())
        self._shared = 0
        self._exclusive = False
        self._waiting = 0

    def acquire(self) -> bool:
        with self._cond:
            self._waiting += 1
            while self._exclusive or self._shared:
                self._cond.wait()
            self._waiting -= 1
            self._exclusive = True
        return True

    def release(self) -> None:
        with self._cond:
            self._exclusive = False
            self._cond.notify_all()

    def __enter__(self) -> bool:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()

    def acquire_shared(self) -> None:
        with self._cond:
            while self._exclusive or self._waiting:
                self._cond.wait()
            self._shared += 1

    def release_shared(self) -> None:
        with self._cond:
            self._shared -= 1
            if not self._shared:
                self._cond.notify_all()

    @contextmanager
    def shared(self):
        """The shared side, as a context manager."""
        self.acquire_shared()
        try:
            yield
        finally:
            self.release_shared()


RUN_LOCK = SharedRunLock()
"""Held (exclusive) while MuJoCo's process-global hooks belong to one run (its control
callback, its warning handler): runs in threads of one process take turns instead of sharing
them (tests/test_threads.py); held shared by the compiled loops of
experiments/sim/native_loop.py, which run at the same time, and by a model compiling."""


def build_model(scenario: Scenario | None = None) -> mujoco.MjModel:
    """The compiled model of a scenario (default: the paper scenario).

    The compiler runs MuJoCo's forward functions on an mjData of its own, so it calls
    whatever mjcb_control is installed: it waits while a Python driver owns the hooks (RUN_LOCK's
    exclusive side: a Python callback handed the compiler's mjData raised "Python exception
    raised"), and compiles beside the compiled loops (the shared side: their native callback
    does nothing for an mjData it does not know). Taking the exclusive side here made every
    compile wait for the other threads' whole runs, which serialised a study whose runs each
    compile a plant of their own (2 threads gave one core's speed)."""
    spec = build_spec(scenario)
    with RUN_LOCK.shared():
        return spec.compile()


def _qpos_adr(model: mujoco.MjModel) -> np.ndarray:
    return np.array([model.joint(n).qposadr[0] for n in QPOS_NAMES])


def home_state(scenario: Scenario | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(q, q̇), each (9,), of the plant at the planned start pose: the "home" keyframe (the
    plant's own consistent configuration, which differs from the model's if its lengths do)."""
    sc = Scenario() if scenario is None else scenario
    tr = sc.trajectory
    q, qd, _ = object_to_joints(sc.plant_system, tr.start, tr.velocity, None, tr.elbows)
    return q, qd


def set_state(
    model: mujoco.MjModel, data: mujoco.MjData, q: npt.ArrayLike, qd: npt.ArrayLike | None = None
) -> None:
    """Write the analytic q, q̇ (each (9,), order of :data:`QPOS_NAMES`) into qpos, qvel.

    q̇ = None sets zero velocities. Derived quantities are not updated: call mj_forward.
    """
    adr = _qpos_adr(model)
    data.qpos[adr] = np.asarray(q, dtype=float)
    dof = np.array([model.joint(n).dofadr[0] for n in QPOS_NAMES])
    data.qvel[dof] = 0.0 if qd is None else np.asarray(qd, dtype=float)


def start_state(model: mujoco.MjModel, data: mujoco.MjData, scenario: Scenario) -> None:
    """The run's initial state: the home pose and velocity (:func:`home_state`), time 0, and
    with the frictional grasp the fingers settled onto the object
    (experiments.sim.gripper.settle_fingers; data is then forwarded)."""
    q0, dq0 = home_state(scenario)
    set_state(model, data, q0, dq0)
    data.time = 0.0
    if _friction(scenario):
        gripper_mod.settle_fingers(model, data)


def weld_violation(
    model: mujoco.MjModel, data: mujoco.MjData, update: bool = True
) -> tuple[float, float]:
    """Largest position (m) and rotation (rad) mismatch of the two welds, from the site frames.

    Args:
        update: first run mj_kinematics so the sites belong to the current qpos (after mj_step
            data.site_xpos still holds the pre-step positions). Only kinematic fields change.
    """
    if update:
        mujoco.mj_kinematics(model, data)
    pos = rot = 0.0
    qa, qb, qrel = np.empty(4), np.empty(4), np.empty(4)
    for hand, obj in WELDS:
        a, b = data.site(hand), data.site(obj)
        pos = max(pos, float(np.linalg.norm(a.xpos - b.xpos)))
        mujoco.mju_mat2Quat(qa, a.xmat)
        mujoco.mju_mat2Quat(qb, b.xmat)
        mujoco.mju_negQuat(qa, qa)
        mujoco.mju_mulQuat(qrel, qa, qb)
        rot = max(rot, 2.0 * float(np.arctan2(np.linalg.norm(qrel[1:]), abs(qrel[0]))))
    return pos, rot


def write_paper_model(path: Path = PAPER_MODEL_PATH) -> Path:
    """Regenerate the checked-in paper model and its scene (beside it) from the default
    Scenario."""
    path.write_text(to_xml(Scenario()))
    (path.parent / SCENE_PATH.name).write_text(scene_xml(Scenario(), model_file=path.name))
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=PAPER_MODEL_PATH, help="output MJCF path")
    args = parser.parse_args(argv)
    print(f"wrote {write_paper_model(args.out)}")


if __name__ == "__main__":
    main()
