"""System, trajectory, control and simulation parameters (SI units throughout).

The defaults are the paper's system (Özkan & Özgören, section 8). Values the paper does not give
are marked "not in the paper" with the reason for the choice made here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "JOINTS",
    "ARMS",
    "SystemParams",
    "TrajectoryParams",
    "ControlParams",
    "SimParams",
    "PlantParams",
    "SensorParams",
    "ChecksParams",
    "GraspParams",
    "Scenario",
    "PAPER_START",
]

JOINTS: tuple[str, ...] = ("L1", "L2", "L3", "R1", "R2", "R3")
"""Joint names in the order of the generalized coordinates q[0:6]."""

ARMS: tuple[str, ...] = ("L", "R")

PAPER_START: tuple[float, float, float] = (0.1582, 0.0498, 0.0)
"""Start pose (x_p, y_p, θ_b) in (m, m, rad) of the embedded paper scenario.

Not in the paper (it was only in the lost figures 2-3). Chosen by
``experiments/find_start_pose.py``: the L12-R1 ASC of the planned motion falls at t = 3.04 s
and the F0* = 50 N neighbourhood is 2.84-3.24 s (see README, "The paper scenario").
"""


@dataclass(frozen=True)
class SystemParams:
    """Geometry and masses of two identical planar 3R arms holding one object.

    Links 1 and 2 are point masses (paper, Ek B); the third links belong to the object, whose
    combined mass m3 has its centre at P and inertia I3 about P.
    """

    a0: float = 0.5
    """Distance between the two arm bases along x, m (paper)."""
    a1: float = 0.25
    """Length of link 1, m (paper)."""
    a2: float = 0.2
    """Length of link 2, m (paper)."""
    b1: float = 0.125
    """Joint 1 to the point mass of link 1, m (not in the paper: midpoint a1/2)."""
    b2: float = 0.1
    """Joint 2 to the point mass of link 2, m (not in the paper: midpoint a2/2)."""
    b3: float = 0.2
    """Wrist (joint 3) to P, both arms, m (paper). a3 = 2 b3 is the object length."""
    m1: float = 0.5
    """Mass of link 1, kg (paper)."""
    m2: float = 0.4
    """Mass of link 2, kg (paper)."""
    m3: float = 0.6
    """Mass of the object plus both third links, centre at P, kg (paper)."""
    g: float = 9.81
    """Gravitational acceleration along -y, m/s² (not in the paper: standard value)."""
    I3: float | None = None
    """Inertia of object + third links about P, kg m²; None means m3 a3² / 12 (paper, Ek B)."""
    mjcf: str | None = None
    """A mechanism of your own instead of the paper's pair: an MJCF file (relative to the
    scenario file) with hinge/slide joints, an equality constraint closing the loop, motors on
    the actuated joints and a task site (docs/mechanisms.md); the numerical route. Its plan is
    [trajectory] start and velocity of the task site (x, y, or x, y, θ with three motors).
    The commands asc and run take it so far."""
    task_site: str = "task"
    """The site of system.mjcf whose planned motion [trajectory] gives."""

    @property
    def a3(self) -> float:
        """Object length between the two wrists, a3 = b3L + b3R = 2 b3, m."""
        return 2.0 * self.b3

    @property
    def inertia3(self) -> float:
        """I3 in kg m², derived as m3 a3² / 12 unless given."""
        return self.m3 * self.a3**2 / 12.0 if self.I3 is None else float(self.I3)


@dataclass(frozen=True)
class TrajectoryParams:
    """Planned motion of the object: constant velocities from a start pose (paper, section 8)."""

    start: tuple[float, float, float] = PAPER_START
    """(x_p, y_p, θ_b) at t = 0, (m, m, rad)."""
    velocity: tuple[float, float, float] = (0.0416, 0.0208, 0.05)
    """(ẋ_p, ẏ_p, θ̇_b), (m/s, m/s, rad/s) (paper)."""
    duration: float = 10.0
    """Length of the motion, s (paper)."""
    elbows: tuple[int, int] = (1, 1)
    """Elbow signs (σ_L, σ_R) = sign of sin θ2j (not in the paper; chosen with the start pose)."""


@dataclass(frozen=True)
class ControlParams:
    """Actuation set, PD command law and the paper's ASC method (section 7)."""

    actuated: tuple[str, ...] = ("L1", "L2", "R1")
    """Actuated joints (paper: L12-R1). Three joints: non-redundant; 4-6: minimum-norm torques."""
    kp: float = 100.0
    """PD position gain on the right-arm joints, 1/s² (not in the paper)."""
    kd: float = 20.0
    """PD velocity gain on the right-arm joints, 1/s (not in the paper; critical damping 2√kp)."""
    method: str = "paper"
    """"paper": bounded F0 (eq. 58) with minimum-norm deviations (eq. 56); "none": plain PD.
    Beyond the paper (section 7, remedies i-iii): "redundant" (4-6 actuated joints, weighted
    minimum-norm torques), "switch" (hand over to another non-redundant set near an ASC),
    "consistent" (a planned correction that satisfies eq. 49 at the ASC); controller/methods.py.
    "pd": the baseline, a joint PD on the plan with no model (pd_kp, pd_kd)."""
    F0_max: float = 50.0
    """Saturation value F0* of |F0|, N (paper); "grasp": derived from the frictional grasp's
    capacity ([grasp], controller/grasp.py), resolved when the scenario is loaded."""
    pd_kp: float = 5.0
    """Method "pd": joint position gain, N m/rad (not in the paper: the bandwidth of the law's
    PD, 10 rad/s with damping 1, on a joint of 0.05 kg m²: kp = I ω², kd = 2 ζ I ω)."""
    pd_kd: float = 1.0
    """Method "pd": joint velocity gain, N m s/rad (see pd_kp)."""
    window: str | tuple[float, float] = "threshold"
    """"threshold": neighbourhood where |F0| (eq. 57) on the planned motion exceeds F0* (one
    that reaches the motion's end closes 1 µs past it, beyond the roundoff of the simulated
    clock: controller.law.END_MARGIN_S); an explicit [t0, t1] in s; or "state": active while
    the ASC measure of the measured state
    (controller.asc.asc_sine, |sin θ3R| near the L1-L2-R1 ASC) is below epsilon, with
    hysteresis (off again above epsilon_off). A mechanism of system.mjcf takes "threshold", [t0,
    t1] or "force" (wherever the law's |F0| exceeds F0*), its default when not given."""
    epsilon: float | None = None
    """Window "state": the measure below which the method switches on (dimensionless, in
    (0, 1)); None: the mean measure of the planned motion at the edges of the threshold
    window of F0* (not in the paper, which leaves ε open)."""
    epsilon_off: float | None = None
    """Window "state": the measure above which it switches off again; None: 1.1 epsilon."""
    rate_hz: float = 0.0
    """Control rate, Hz: 0 evaluates the law at every integrator stage (continuous); otherwise
    the law runs at this rate on the sensors' reading and its torques are held between ticks
    (zero-order hold). 1/rate must be a whole number of timesteps."""
    delay_s: float = 0.0
    """Transport delay of the torques, s: a torque computed at a tick is applied this much later
    (a whole number of timesteps; needs rate_hz > 0)."""
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Diagonal of Ŵ_R (eq. 52) for the deviations of θ̈1R, θ̈2R, θ̈3R (paper: identity). A
    mechanism of system.mjcf: the first n (one per motor), W of the deviation in the PD's
    coordinates (pd_joints, else the task's)."""
    pd_joints: tuple[str, ...] = ()
    """A mechanism of system.mjcf (docs/mechanisms.md): the joints whose angles the PD
    tracks, one per motor (independent coordinates of the closed chain, e.g. ["R1", "R2",
    "R3"] for the paper's pair: the analytic law's θR); empty: the task site's x, y [, θ]. The
    paper pair's analytic route always has its PD on θR (section 8)."""
    F0_line: tuple[str, ...] = ()
    """A mechanism: two passive hinges [a, b]: F0 is the force through a along the line from
    b, N (for the paper's pair ["R3", "R2"]: the paper's F0 along link 2R); empty: λ's
    component along the passive block's singular direction, in the closure rows' units
    (experiments/mechanism/force.py)."""
    bound: str = "eq58"
    """How F0 is bounded where the method acts: "eq58" (the paper's eq. 58, the analytic
    route's only rule) or "clip" (to ±F0*; a mechanism only). A mechanism's default when not
    given: "clip"."""
    closed_state: bool = False
    """A mechanism with pd_joints: the law reads only those joints' angles and rates and
    rebuilds the closed chain's state from them, as the analytic law rebuilds the chain from θR
    (false: it reads the simulator's whole state)."""
    torque_weights: tuple[float, float, float, float, float, float] = (1.0,) * 6
    """Method "redundant": weights w_j of Σ w_j τ_j², which the torques of the redundant set
    minimise at every instant, per joint L1 L2 L3 R1 R2 R3 (those not actuated are unused),
    1/(N m)² up to a common factor (not in the paper; all 1: plain minimum norm)."""
    switch_sets: str | tuple[str, ...] = "all"
    """Method "switch": candidate non-redundant sets to hand over to near an ASC of the
    actuated (nominal) set, e.g. ["L1-L2-R3", "L1-R1-R2"]; "all": the other 19 (not in the
    paper). MuJoCo gets motors on the union of the nominal and candidate joints."""
    switch_thresholds: tuple[float, float] = (0.01, 0.02)
    """Method "switch": (c_off, c_on), dimensionless inverse condition numbers of the scaled
    9x9 matrix [B_S | Φ_qᵀ] (controller/conditioning.py): leave the active set when its c falls
    below c_off, take a set only if its c is at least c_on, return to the nominal set when its
    c exceeds c_on (hysteresis, 0 < c_off < c_on < 1; not in the paper: on the paper motion
    c of L1-L2-R1 is 0.03-0.08 away from its ASC)."""
    consistent_deviation: float = 0.02
    """Method "consistent": the planned peak path deviation |P - P*| of the correction around
    each ASC, m; it sets the correction's half-width (deviation ~ width², peak F0 ~ 1/width;
    not in the paper: 0.02 m = 5 % of the object length a3)."""
    optimal_deviation: float = 0.02
    """Method "optimal": the largest |P - P*| the optimised passage may take, m (a constraint
    at every collocation point; not in the paper)."""
    optimal_orientation_deviation: float = 0.05
    """Method "optimal": the largest |θb - θb*| of the object's orientation on the passage, rad
    (0.05 rad moves the object's ends by 10 mm; without it the optimum of the paper's scenario
    turns the object by 25°)."""
    optimal_half_width: float = 0.5
    """Method "optimal": half-width of the window around each ASC crossing of the plan that
    the optimisation replaces, s (shrunk to fit the motion and the next window). The passage
    cannot lower the plan's torques at its joins (C2: they are the plan's): at 0.3 s the paper
    motion's plan needs 6.26 N m there, at 0.5 s 4.26 N m (docs/methods.md)."""
    optimal_nodes: int = 60
    """Method "optimal": collocation intervals per window (Hermite-Simpson; 60 on the default
    1 s window: a node every 17 ms, where the interpolated reference meets eq. 49 to 0.5 %)."""
    optimal_deviation_weight: float = 0.0
    """Method "optimal": weight w of the path deviation in the objective ∫ (τᵀτ + w |P - P*|²)
    dt, (N m / m)² (0: the torques alone)."""
    lqr_reference: str = "optimal"
    """Method "lqr": the consistent reference it tracks: "optimal" (any 3-joint set) or
    "consistent" (L1-L2-R1)."""
    controller: str | None = None
    """A controller of your own instead of control.method (docs/your-controller.md):
    "package.module:Class" or "path/to/file.py:Class" (Python), "path/to/libx.so" (C, the
    ABI of asc_testbed/include/asc_controller.h), "tcp://127.0.0.1:PORT" or "ipc://PATH"
    (another process in lockstep over ZeroMQ). Relative paths are taken from the scenario
    file's folder. The scenario runs the code it names, like a pytest plugin."""
    params: tuple[tuple[str, object], ...] = ()
    """[control.params]: the controller's own table, handed to it in its spec (numbers,
    strings, booleans, lists); sweeps can grid its keys as control.params.NAME."""
    privileged: bool = False
    """A user controller also observes the true joint state (q_true, dq_true), not only the
    sensors' reading."""
    timeout_s: float = 10.0
    """A controller in another process must answer each tick within this time, s."""
    launch: tuple[str, ...] = ()
    """A controller over ZeroMQ: the command that starts its process, e.g. ["{python}",
    "client.py", "{endpoint}"] ({endpoint}: the endpoint the testbed bound, {python}: the
    testbed's own interpreter), run in launch_dir before the run and ended after it; its stderr
    is shown and names the cause when it dies. Empty: you start the controller yourself."""
    launch_dir: str | None = None
    """The folder control.launch runs in; None: the folder of the scenario file that set
    control.launch (the working directory for --set); a relative folder is taken from the
    scenario file's folder."""
    allow_network: bool = False
    """Let a tcp control.controller bind a non-loopback address (its port is then reachable
    from other machines, without authentication); false: loopback addresses only."""
    lqr_weights: tuple[float, float, float] = (25.0, 0.5, 1.0)
    """Method "lqr": (q_θ, q_θ̇, r) of Q = diag(q_θ I, q_θ̇ I), R = r I in the cost
    ∫ (δxᵀ Q δx + δτᵀ R δτ) dt, δx = (θR, θ̇R) - reference, δτ in N m; units (N m/rad)²,
    (N m s/rad)² per r. The default gives about the PD's bandwidth (10 rad/s, damping 1) on a
    joint of 0.05 kg m²."""


@dataclass(frozen=True)
class PlantParams:
    """The simulated arms (MuJoCo runs): where the plant differs from the law's model.

    The geometry and mass keys are those of [system], as absolute values; a key not given here
    takes [system]'s value, and a derived default (I3 = m3 a3²/12 when I3 is given nowhere) is
    derived from the plant's own values. The law keeps using [system].
    """

    a0: float | None = None
    """Base distance, m (default: [system] a0)."""
    a1: float | None = None
    """Link 1 length, m (default: [system] a1)."""
    a2: float | None = None
    """Link 2 length, m (default: [system] a2)."""
    b1: float | None = None
    """Joint 1 to the mass of link 1, m (default: [system] b1)."""
    b2: float | None = None
    """Joint 2 to the mass of link 2, m (default: [system] b2)."""
    b3: float | None = None
    """Wrist to P, m (default: [system] b3)."""
    m1: float | None = None
    """Mass of link 1, kg (default: [system] m1)."""
    m2: float | None = None
    """Mass of link 2, kg (default: [system] m2)."""
    m3: float | None = None
    """Mass of the object plus the third links, kg (default: [system] m3)."""
    g: float | None = None
    """Gravitational acceleration, m/s² (default: [system] g)."""
    I3: float | None = None
    """Inertia of object + third links about P, kg m² (default: [system] I3 if given there,
    else m3 a3²/12 of the plant's own m3 and b3)."""
    damping: tuple[float, float, float, float, float, float] = (0.0,) * 6
    """Viscous joint damping per joint L1 L2 L3 R1 R2 R3, N m s/rad (MuJoCo joint damping)."""
    frictionloss: tuple[float, float, float, float, float, float] = (0.0,) * 6
    """Dry joint friction per joint L1..R3, N m (MuJoCo frictionloss)."""
    armature: tuple[float, float, float, float, float, float] = (0.0,) * 6
    """Rotor inertia reflected to each joint L1..R3, kg m² (MuJoCo armature)."""
    torque_limit: float | tuple[tuple[str, float], ...] | None = None
    """Motor saturation, N m: one number for every motor, a list with one number per joint of
    control.actuated, or a table {L1 = 20.0}; None: unlimited. The law's command is clipped
    and the applied torque is what the run reports."""
    mass_scale: float = 1.0
    """A mechanism of system.mjcf only: every body's mass and inertia of the simulated file
    multiplied by this factor (1.1: +10 %); the law keeps the nominal file."""
    mjcf: str | None = None
    """A mechanism of system.mjcf only: another MJCF file simulated in its place, with the
    same joints and motors (relative to the scenario file; with --set to the working
    directory); the law keeps system.mjcf."""
    joint_damping: tuple[tuple[str, float], ...] | None = None
    """A mechanism of system.mjcf only: viscous damping of the simulated file's joints, a
    table {joint = N m s/rad} (replaces the file's value of those joints)."""


@dataclass(frozen=True)
class SensorParams:
    """What the law may see of the plant (needs control.rate_hz > 0 unless exact)."""

    encoder_counts: int = 0
    """Encoder counts per revolution of each joint, 0 = exact angles (a measured angle is
    the true one rounded to a multiple of 2π/counts)."""
    position_noise_rad: float = 0.0
    """Standard deviation of Gaussian noise on each measured angle, rad (before the encoder's
    rounding)."""
    velocity_noise_rad_s: float = 0.0
    """Standard deviation of Gaussian noise on each measured rate, rad/s."""
    velocity: str = "exact"
    """"exact": the true rates (plus noise); "difference": the backward difference of the
    measured angles at the control rate."""
    velocity_filter_hz: float = 0.0
    """Cut-off of a first-order low-pass on the measured rates, Hz; 0 = none."""
    wrist_force_noise_N: float = 0.0
    """Standard deviation of Gaussian noise on each force component of the two wrist
    force/torque readings a user controller sees (controller/contract.py), N."""
    wrist_moment_noise_Nm: float = 0.0
    """Standard deviation of Gaussian noise on the two wrist moment readings, N m."""
    seed: int = 0
    """Seed of the noise (numpy PCG64): the same draws in every executor."""


@dataclass(frozen=True)
class SimParams:
    """Time stepping of MuJoCo and of the analytic planner, and MuJoCo's weld settings.

    The MuJoCo defaults are the measured choice of ``experiments/weld_study.py`` (table in
    ``mjcf/README.md``): weld violation below 1e-6 m and rad over the paper run.
    """

    timestep: float = 0.00025
    """MuJoCo time step, s."""
    integrator: str = "RK4"
    """MuJoCo integrator: "RK4", "implicitfast", "implicit", "Euler" or "discrete"."""
    solref: tuple[float, float] = (0.0005, 1.0)
    """Weld solref (timeconst s, dampratio); timeconst ≥ 2 timestep (refused below: MuJoCo would
    raise it silently, refsafe)."""
    solimp: tuple[float, float, float] = (0.9999, 0.9999, 0.001)
    """Weld solimp (dmin, dmax, width m)."""
    tolerance: float = 1e-10
    """MuJoCo solver tolerance."""
    iterations: int = 100
    """MuJoCo solver iterations."""
    plan_timestep: float = 0.001
    """RK4 step of the analytic planner (``asc-testbed plan``), s."""


@dataclass(frozen=True)
class ChecksParams:
    """Gates on a run's result for continuous integration (controller/checks.py).

    Each limit is compared with the run's summary, whose peaks cover every step and every
    law call (controller/verdict.py); a check not given is not made. A failed check makes
    plan, run and sweep exit with status 1.
    """

    max_abs_torque_Nm: float | tuple[tuple[str, float], ...] | None = None
    """Largest allowed |τ_j|, N m: one number for every motor of the run, or a table per
    joint ({L1 = 25.0, L2 = 12.0}; only those joints are checked)."""
    max_abs_F0_N: float | None = None
    """Largest allowed |F0| (the bounded force of the active set), N."""
    max_path_deviation_m: float | None = None
    """Largest allowed |P - P*|, m."""
    max_weld_violation_m: float | None = None
    """Largest allowed weld position violation, m (MuJoCo runs only; not applicable to plan)."""
    max_slip_m: float | None = None
    """Largest allowed slip of the object in a gripper, m ([grasp] model = "friction" only:
    the pads' displacement over the object, every step; not applicable otherwise)."""
    max_task_deviation_m: float | None = None
    """A mechanism of system.mjcf only: largest allowed |x − x*| of the task site's position,
    m, every step."""
    max_closure_residual: float | None = None
    """A mechanism of system.mjcf only: largest allowed |Φ| of MuJoCo's soft loop closure,
    m (rad for a weld's rotation rows), every step."""
    min_grasp_margin: float | None = None
    """Smallest allowed grasp margin, 1 - the used fraction of a gripper's friction capacity
    ([grasp] model = "friction" only; controller/grasp.py), every step."""
    require_completed: bool = True
    """The run must complete (no NaN, no MuJoCo warning, no uncovered ASC, in reach)."""


@dataclass(frozen=True)
class GraspParams:
    """How the hands hold the object (MuJoCo runs; docs/grasp.md derives every number).

    "weld": each hand is welded to the object (the paper's rigid grasp). "friction": each
    wrist carries a two-finger gripper that squeezes the object normal to the plane of motion
    with a constant force; the in-plane wrench reaches the object through the pads' friction
    only, and the run measures the slip and the margin at every step (experiments/sim/
    gripper.py, controller/grasp.py). The contact settings' defaults are the measured choice
    of experiments/studies/grasp_study.py.
    """

    model: str = "weld"
    """"weld" (default; the runs are unchanged bit for bit) or "friction"."""
    grip_force_N: float = 50.0
    """Squeeze of each finger, N: a constant force actuator on each of the gripper's two
    fingers (not one of the chain's motors). Each gripper presses the object with N = 2 F_g
    in total (both faces), so its force capacity is μ N = 2 μ F_g."""
    friction: float = 1.0
    """Sliding friction coefficient μ of the pads on the object (MuJoCo's default, rubber on
    a dry surface)."""
    pad_separation_m: float = 0.08
    """Distance s between a finger's two pads along the object, m (the pads sit at ±s/2 about
    the gripper centre G, b3/2 from the wrist on link 3; s < b3). Moment capacity μ F_g s."""
    pad_radius_m: float = 0.005
    """Radius of the spherical pads, m (point contacts with the object's faces)."""
    finger_mass_kg: float = 0.01
    """Mass of each finger, kg; taken out of link 3's inertial, so that the hand with its
    fingers keeps the model's mass, centre and inertia."""
    cone: str = "elliptic"
    """MuJoCo friction cone: "elliptic" (MuJoCo's advice for grasping) or "pyramidal"."""
    impratio: float = 100.0
    """MuJoCo's ratio of frictional to normal constraint impedance (> 1: stiffer friction,
    less creep; MuJoCo recommends it with elliptic cones for grasping)."""
    pad_solref: tuple[float, float] = (0.0002, 1.0)
    """solref of the pad contacts (timeconst s, dampratio); timeconst ≥ 2 timestep. MuJoCo's
    friction holds velocities, not positions: two bodies moving together drift apart at
    about |J̇ q̇| timeconst / 2 (the constraint omits J̇ q̇), so the timeconst is the floor
    of 2 timesteps of the friction model's 0.1 ms (docs/grasp.md)."""
    pad_solimp: tuple[float, float, float] = (0.9999, 0.9999, 0.001)
    """solimp of the pad contacts (dmin, dmax, width m)."""
    priority: int = 1
    """Geom priority of the pads over the object: the pads' friction, solref and solimp make
    the contact."""
    noslip_iterations: int = 0
    """MuJoCo's noslip solver iterations after the main solver (0: none)."""
    slip_tolerance_m: float = 0.001
    """A gripper has slipped when a pad has moved this far over the object, m."""
    drop_slip_m: float | None = None
    """A gripper has dropped the object when a pad has moved this far over it, m (None: half
    the pad separation) or when a finger has lost contact; the run ends there."""
    safety_factor: float = 2.0
    """control.F0_max = "grasp": F0* = sqrt((2 μ F_g)² - W²) / safety_factor, with W the
    object's weight share per gripper (controller/grasp.py)."""


@dataclass(frozen=True)
class Scenario:
    """One fully resolved scenario: everything a run depends on."""

    system: SystemParams = field(default_factory=SystemParams)
    trajectory: TrajectoryParams = field(default_factory=TrajectoryParams)
    control: ControlParams = field(default_factory=ControlParams)
    sim: SimParams = field(default_factory=SimParams)
    plant: PlantParams = field(default_factory=PlantParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    checks: ChecksParams = field(default_factory=ChecksParams)
    grasp: GraspParams = field(default_factory=GraspParams)

    @property
    def plant_system(self) -> SystemParams:
        """The simulated arms' geometry and masses: [plant], completed from [system]."""
        from dataclasses import fields as _fields

        sys_ = self.system
        values = {}
        for f in _fields(SystemParams):
            # (system.mjcf's plant twin plant.mjcf is another mechanism file, not the pair's)
            v = None if f.name == "mjcf" else getattr(self.plant, f.name, None)
            values[f.name] = getattr(sys_, f.name) if v is None else v
        return SystemParams(**values)

    @property
    def ideal(self) -> bool:
        """True if the plant is the model, control continuous and the sensors exact."""
        return (
            self.plant == PlantParams()
            and self.control.rate_hz == 0.0
            and self.control.delay_s == 0.0
            and self.sensors == SensorParams()
        )
    @property
    def n_steps(self) -> int:
        """Number of MuJoCo time steps of the motion."""
        return int(round(self.trajectory.duration / self.sim.timestep))
