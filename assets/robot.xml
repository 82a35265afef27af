<!--
  The robot: a flat hull (an ellipsoid 0.66 x 0.44 x 0.14 m) driven by six thrusters, four vectored
  horizontal ones (surge, sway, yaw) and two vertical ones (heave). Roll and pitch are left to the
  righting moment between the centre of buoyancy (the hull's centre) and the ballast below it.

  Water physics (see hri_sim/world/builder.py, which sets what depends on the scenario):
  * buoyancy: the hull body gets gravcomp = (hull + ballast mass) / hull mass, an upward force at
    the hull's centre equal to the robot's whole weight; the ballast body (gravcomp 0) hangs
    0.12 m below it (a keel weight), so a tilt is met by a righting couple of m_ballast * g * 0.12 * sin(tilt), 3.5 N m per radian.
    Total mass 21.8 kg = 1025 kg/m^3 x the hull ellipsoid's volume: neutrally buoyant in sea water.
  * drag, lift and added mass: MuJoCo's ellipsoid fluid model on the hull geom (fluidshape).
  * thrusters: site motors along each site's +z axis with a first-order lag (dyntype filterexact,
    time constant 0.15 s) and saturation (ctrlrange -1..1, gain 10 N per thruster).
  Body frame: x forward, y left, z up.
-->
<mujoco model="robot">
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" density="0" group="1"/>
    </default>
    <default class="thruster">
      <site type="cylinder" size="0.035 0.03" rgba="0.12 0.12 0.12 1" group="1"/>
      <general dyntype="filterexact" dynprm="0.15" gaintype="fixed" gainprm="10" biastype="none"
               ctrllimited="true" ctrlrange="-1 1" gear="0 0 1 0 0 0"/>
    </default>
  </default>

  <asset>
    <material name="hull" rgba="0.95 0.72 0.08 1" specular="0.3" shininess="0.4" reflectance="0"/>
    <material name="dark" rgba="0.12 0.12 0.12 1" specular="0.1" reflectance="0"/>
    <material name="lens" rgba="0.05 0.06 0.10 1" specular="0.8" shininess="0.9" reflectance="0"/>
    <material name="lamp_off" rgba="0.55 0.55 0.50 1" emission="0" reflectance="0"/>
    <material name="lamp_on" rgba="1.0 0.97 0.75 1" emission="1" reflectance="0"/>
  </asset>

  <worldbody>
    <body name="base">
      <!-- The one geom the fluid model, contacts and buoyancy see. Mass: 18.8 kg. -->
      <geom name="hull" type="ellipsoid" size="0.33 0.22 0.07" mass="18.8" material="hull"
            fluidshape="ellipsoid" friction="0.5 0.005 0.0001"/>
      <geom name="camera_housing" class="visual" type="cylinder" size="0.045 0.02"
            pos="0.315 0 0.01" zaxis="1 0 0" material="lens"/>
      <geom name="lamp" class="visual" type="sphere" size="0.035" pos="0.16 0 0.075"
            material="lamp_off"/>
      <geom name="mast" class="visual" type="capsule" size="0.012" fromto="-0.25 0 0.06 -0.25 0 0.16"
            material="dark"/>

      <body name="ballast" pos="0 0 -0.12">
        <inertial pos="0 0 0" mass="3.0" diaginertia="0.002 0.002 0.002"/>
      </body>

      <!-- Forward camera (looks along body +x, image up = body +z) and a chase view. -->
      <camera name="eye" pos="0.34 0 0.01" xyaxes="0 -1 0 0 0 1" fovy="60"/>
      <camera name="chase" pos="-1.7 0 0.65" xyaxes="0 -1 0 0.225 0 0.974" fovy="60"/>

      <!-- Acknowledgement light: a spotlight ahead plus the lamp geom, off until flashed. -->
      <light name="ack" pos="0.16 0 0.09" dir="1 0 -0.05" mode="fixed" directional="false"
             cutoff="35" exponent="4" attenuation="1 0.1 0" diffuse="0.3 0.3 0.27" specular="0 0 0"
             castshadow="false" active="false"/>

      <!-- Thruster sites: +z of each site is the direction its positive thrust pushes the hull. -->
      <site name="thruster_fl" class="thruster" pos="0.20 0.17 0" zaxis="0.7071 -0.7071 0"/>
      <site name="thruster_fr" class="thruster" pos="0.20 -0.17 0" zaxis="0.7071 0.7071 0"/>
      <site name="thruster_rl" class="thruster" pos="-0.20 0.17 0" zaxis="0.7071 0.7071 0"/>
      <site name="thruster_rr" class="thruster" pos="-0.20 -0.17 0" zaxis="0.7071 -0.7071 0"/>
      <site name="thruster_vl" class="thruster" pos="0 0.19 0" zaxis="0 0 1"/>
      <site name="thruster_vr" class="thruster" pos="0 -0.19 0" zaxis="0 0 1"/>
      <site name="centre_of_buoyancy" pos="0 0 0" size="0.01" group="3"/>
    </body>
  </worldbody>

  <actuator>
    <general name="thruster_fl" class="thruster" site="thruster_fl"/>
    <general name="thruster_fr" class="thruster" site="thruster_fr"/>
    <general name="thruster_rl" class="thruster" site="thruster_rl"/>
    <general name="thruster_rr" class="thruster" site="thruster_rr"/>
    <general name="thruster_vl" class="thruster" site="thruster_vl"/>
    <general name="thruster_vr" class="thruster" site="thruster_vr"/>
  </actuator>
</mujoco>
