<!-- A 3-RRR planar parallel robot: three legs of two links each (proximal 0.15 m, distal
     0.15 m) from the base joints A1 = (0, 0), A2 = (0.4, 0), A3 = (0.2, 0.35) (motors) to a
     triangular platform of circumradius 0.05 m (docs/mechanisms.md). Leg 1 carries the
     platform on its hinge C1; legs 2 and 3 are pinned to it at C2, C3 by <connect>s. The
     platform's attachment points sit at 210, 330 and 90 degrees in its frame, whose origin is
     at C1; the task site is the platform's centre, its angle the platform's. Each link 0.1 kg
     at its midpoint, the platform 0.1 kg at its centre. Vertical plane x-y, gravity -y. The
     type-2 singularity: the three distal links' lines through one point. -->
<mujoco model="three_rrr">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.00025" integrator="RK4" gravity="0 -9.81 0" solver="Newton"
          tolerance="1e-10" iterations="100">
    <flag contact="disable"/>
  </option>

  <default>
    <joint type="hinge" axis="0 0 1"/>
    <geom type="capsule" size="0.006" contype="0" conaffinity="0" rgba="0.35 0.45 0.75 1"/>
    <site size="0.008" rgba="0.9 0.2 0.2 1"/>
  </default>

  <worldbody>
    <body name="proximal_1" pos="0 0 0">
      <joint name="A1"/>
      <inertial pos="0.075 0 0" mass="0.1" diaginertia="0.0001875 0.0001875 0.0001875"/>
      <geom fromto="0 0 0 0.15 0 0"/>
      <body name="distal_1" pos="0.15 0 0">
        <joint name="B1"/>
        <inertial pos="0.075 0 0" mass="0.1" diaginertia="0.0001875 0.0001875 0.0001875"/>
        <geom fromto="0 0 0 0.15 0 0"/>
        <body name="platform" pos="0.15 0 0">
          <joint name="C1"/>
          <inertial pos="0.0433012701892219 0.025 0" mass="0.1" diaginertia="0.000125 0.000125 0.000125"/>
          <geom type="capsule" fromto="0 0 0 0.0866025403784439 0 0"/>
          <geom type="capsule" fromto="0.0866025403784439 0 0 0.0433012701892219 0.075 0"/>
          <geom type="capsule" fromto="0.0433012701892219 0.075 0 0 0 0"/>
          <site name="task" pos="0.0433012701892219 0.025 0"/>
          <site name="C2" pos="0.0866025403784439 0 0"/>
          <site name="C3" pos="0.0433012701892219 0.075 0"/>
        </body>
      </body>
    </body>
    <body name="proximal_2" pos="0.4 0 0">
      <joint name="A2"/>
      <inertial pos="0.075 0 0" mass="0.1" diaginertia="0.0001875 0.0001875 0.0001875"/>
      <geom fromto="0 0 0 0.15 0 0"/>
      <body name="distal_2" pos="0.15 0 0">
        <joint name="B2"/>
        <inertial pos="0.075 0 0" mass="0.1" diaginertia="0.0001875 0.0001875 0.0001875"/>
        <geom fromto="0 0 0 0.15 0 0"/>
        <site name="tip_2" pos="0.15 0 0"/>
      </body>
    </body>
    <body name="proximal_3" pos="0.2 0.35 0">
      <joint name="A3"/>
      <inertial pos="0.075 0 0" mass="0.1" diaginertia="0.0001875 0.0001875 0.0001875"/>
      <geom fromto="0 0 0 0.15 0 0"/>
      <body name="distal_3" pos="0.15 0 0">
        <joint name="B3"/>
        <inertial pos="0.075 0 0" mass="0.1" diaginertia="0.0001875 0.0001875 0.0001875"/>
        <geom fromto="0 0 0 0.15 0 0"/>
        <site name="tip_3" pos="0.15 0 0"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <connect name="C2" site1="tip_2" site2="C2" solref="0.0005 1" solimp="0.9999 0.9999 0.001"/>
    <connect name="C3" site1="tip_3" site2="C3" solref="0.0005 1" solimp="0.9999 0.9999 0.001"/>
  </equality>

  <actuator>
    <motor name="A1" joint="A1"/>
    <motor name="A2" joint="A2"/>
    <motor name="A3" joint="A3"/>
  </actuator>

  <keyframe>
    <!-- assembled with the platform's centre at (0.2, 0.13), angle 0 (docs/mechanisms.md) -->
    <key name="home" qpos="-0.30049156278998357 1.7817010113737823 -1.4812094485837988 3.4420842163797767 -1.781701011373782 -0.6024546333849905 -1.9366833868198121"/>
  </keyframe>
</mujoco>
