<!-- The paper model with visuals only: light, camera and a backdrop/floor that nothing touches
     (contacts are disabled in two_arm_3r.xml and these geoms have contype = conaffinity = 0). -->
<mujoco model="two_arm_3r scene">
  <include file="two_arm_3r.xml"/>

  <statistic center="0.25 0.1 0" extent="0.8"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="-90" elevation="0"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light pos="0.25 0.3 1.5" dir="0 0 -1" directional="true"/>
    <!-- Floor below the workspace: a plane whose normal is +y (gravity is -y). -->
    <geom name="floor" type="plane" size="1 0.3 0.05" pos="0.25 -0.45 0" zaxis="0 1 0"
          material="grid" contype="0" conaffinity="0" group="2"/>
    <!-- Backdrop behind the plane of motion. -->
    <geom name="backdrop" type="plane" size="1 1 0.05" pos="0.25 0.1 -0.1" rgba="0.9 0.9 0.9 1"
          contype="0" conaffinity="0" group="2"/>
    <camera name="front" pos="0.25 0.1 1.3" xyaxes="1 0 0 0 1 0" mode="fixed"/>
  </worldbody>
</mujoco>
