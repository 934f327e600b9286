<!--
ANYmal D for MuJoCo / MJX, written for this project from ../shared/robot/anymal_d_lumped.txt (the
ANYbotics anymal_d_simple_description URDF, BSD 3-Clause, with fixed links merged into the 13 moving
bodies; every body frame is parallel to the base at q = 0).

Collision with the terrain (geom classes "foot", "knee" and "shank"): the foot spheres where the
URDF puts them, a sphere at each knee drive and a capsule on each shank tube (the URDF's shank
cylinder, radius 1.75 cm, on its axis from 3 cm below the knee drive down to the foot sphere), all
primitives that MJX collides with heightfields (envs/model.py switches knees and shanks on and off:
see its docstring; envs/hfield_contacts.py collides them with the surface). The rest of the body
(base box, thighs) and the shanks' collision penalty are represented by probe sites (class "probe",
size = radius) that the environment tests against the terrain height under them: that is how the
paper's thigh/shank collision penalty and the base termination are detected without the large
heightfield sub-grids a box would cost in MJX. No cylinder collides (MJX does not support it); no
self-collision (robot geoms have contype 1, conaffinity 0; the terrain has contype 0, conaffinity
1).

Actuation: one torque motor per joint, clipped at the URDF effort limit (80 N m); the environment
closes the PD loop on the physics step, with gains from its config. Solver settings below are the
defaults that envs/model.py may override from config.
-->
<mujoco model="anymal_d">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.005" iterations="4" ls_iterations="8" impratio="10" cone="elliptic">
    <flag eulerdamp="disable"/>
  </option>

  <default>
    <default class="anymal_d">
      <joint type="hinge" damping="0.0" armature="0.01" frictionloss="0.0"/>
      <motor ctrlrange="-80 80" gear="1"/>
      <site group="4" rgba="1 0.2 0.2 0.3" type="sphere"/>
      <default class="haa">
        <joint axis="1 0 0"/>
      </default>
      <default class="hfe_kfe">
        <joint axis="0 1 0"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="1" density="0" rgba="0.15 0.15 0.15 1"/>
      </default>
      <default class="foot">
        <geom type="sphere" size="0.031455" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001"
              group="3" density="0" rgba="0.1 0.1 0.1 1"/>
      </default>
      <default class="knee">
        <geom type="sphere" size="0.06" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001"
              group="3" density="0" rgba="0.8 0.3 0.1 0.5"/>
      </default>
      <default class="shank">
        <geom type="capsule" size="0.0175" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001"
              group="3" density="0" rgba="0.8 0.3 0.1 0.5"/>
      </default>
      <default class="probe">
        <site type="sphere" group="4"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 6" dir="0 0 -1" directional="true"/>
  <body name="base" pos="0 0 0.6" childclass="anymal_d">
    <freejoint name="root"/>
    <inertial pos="-0.01645 0.00068 -0.01195" mass="26.36305" fullinertia="0.251773 1.46787 1.53396 0.005084 0.023868 0.000583"/>
    <camera name="track" mode="trackcom" pos="0 -2.5 1.2" xyaxes="1 0 0 0 0.45 0.9"/>
    <site name="imu" pos="0 0 0" size="0.01"/>
    <geom class="visual" type="box" size="0.447 0.08075 0.128" pos="0 0 0.016" rgba="0.85 0.45 0.1 1"/>
    <geom class="visual" type="cylinder" size="0.089 0.0741" pos="0.2353 0.08075 0" zaxis="1 0 0"/>
    <geom class="visual" type="cylinder" size="0.089 0.0741" pos="0.2353 -0.08075 0" zaxis="1 0 0"/>
    <geom class="visual" type="cylinder" size="0.089 0.0741" pos="-0.2353 0.08075 0" zaxis="1 0 0"/>
    <geom class="visual" type="cylinder" size="0.089 0.0741" pos="-0.2353 -0.08075 0" zaxis="1 0 0"/>
    <geom class="visual" type="cylinder" size="0.07 0.0678" pos="-0.31 0 0.1585"/>
    <site name="base_probe0" class="probe" pos="0.40 0.06 -0.10" size="0.03"/>
    <site name="base_probe1" class="probe" pos="0.40 -0.06 -0.10" size="0.03"/>
    <site name="base_probe2" class="probe" pos="-0.40 0.06 -0.10" size="0.03"/>
    <site name="base_probe3" class="probe" pos="-0.40 -0.06 -0.10" size="0.03"/>
    <site name="base_probe4" class="probe" pos="0.0 0.0 -0.10" size="0.03"/>
    <site name="base_probe5" class="probe" pos="0.2353 0.08075 0" size="0.089"/>
    <site name="base_probe6" class="probe" pos="0.2353 -0.08075 0" size="0.089"/>
    <site name="base_probe7" class="probe" pos="-0.2353 0.08075 0" size="0.089"/>
    <site name="base_probe8" class="probe" pos="-0.2353 -0.08075 0" size="0.089"/>
    <body name="LF_HIP" pos="0.304 0.109 0">
      <joint name="LF_HAA" class="haa" range="-0.7854 0.6109"/>
      <inertial pos="0.03505 -0.00123 0" mass="0.36586" fullinertia="0.000239 0.000558 0.000443 3e-06 0 0"/>
      <geom class="visual" type="cylinder" size="0.05375 0.06" pos="0.06 0 0" zaxis="1 0 0"/>
      <body name="LF_THIGH" pos="0.069 0.006 0">
        <joint name="LF_HFE" class="hfe_kfe"/>
        <inertial pos="-9e-05 0.09051 -0.14019" mass="5.13220" fullinertia="0.107959 0.10488 0.013933 0.000142 0.000403 0.020059"/>
        <geom class="visual" type="box" size="0.0465 0.0315 0.1425" pos="0 0.09513 -0.1425"/>
        <geom class="visual" type="cylinder" size="0.07 0.0416" pos="0 0.1052 0" zaxis="0 1 0"/>
        <site name="LF_THIGH_probe0" class="probe" pos="0 0.095 -0.09" size="0.05"/>
        <site name="LF_THIGH_probe1" class="probe" pos="0 0.095 -0.19" size="0.05"/>
        <body name="LF_SHANK" pos="0 0.1805 -0.285">
          <joint name="LF_KFE" class="hfe_kfe"/>
          <inertial pos="0.05093 0.00809 -0.09002" mass="0.79598" fullinertia="0.016665 0.018911 0.002531 5.4e-05 0.003549 6.2e-05"/>
          <geom name="LF_KNEE" class="knee" pos="0 0 0"/>
          <geom class="visual" type="box" size="0.0664 0.0415 0.0287" pos="0.06642 0 0"/>
          <geom class="visual" type="capsule" size="0.0175" fromto="0.1 0.00536 0.0337 0.1 0.01411 -0.36208"/>
          <geom name="LF_SHANK" class="shank" fromto="0.1 0.00536 -0.03 0.1 0.00536 -0.31"/>
          <geom name="LF_FOOT" class="foot" pos="0.1 0.01411 -0.36208"/>
          <site name="LF_KNEE_probe" class="probe" pos="0 0 0" size="0.071"/>
          <site name="LF_SHANK_probe0" class="probe" pos="0.1 0.007 -0.11" size="0.03"/>
          <site name="LF_SHANK_probe1" class="probe" pos="0.1 0.011 -0.24" size="0.03"/>
          <site name="LF_FOOT_site" pos="0.1 0.01411 -0.36208" size="0.01"/>
        </body>
      </body>
    </body>
    <body name="RF_HIP" pos="0.304 -0.109 0">
      <joint name="RF_HAA" class="haa" range="-0.6109 0.7854"/>
      <inertial pos="0.03505 0.00123 0" mass="0.36586" fullinertia="0.000239 0.000558 0.000443 -3e-06 0 -0"/>
      <geom class="visual" type="cylinder" size="0.05375 0.06" pos="0.06 0 0" zaxis="1 0 0"/>
      <body name="RF_THIGH" pos="0.069 -0.006 0">
        <joint name="RF_HFE" class="hfe_kfe"/>
        <inertial pos="-9e-05 -0.09051 -0.14019" mass="5.13220" fullinertia="0.107959 0.10488 0.013933 -0.000281 0.000242 -0.020059"/>
        <geom class="visual" type="box" size="0.0465 0.0315 0.1425" pos="0 -0.09513 -0.1425"/>
        <geom class="visual" type="cylinder" size="0.07 0.0416" pos="0 -0.1052 0" zaxis="0 1 0"/>
        <site name="RF_THIGH_probe0" class="probe" pos="0 -0.095 -0.09" size="0.05"/>
        <site name="RF_THIGH_probe1" class="probe" pos="0 -0.095 -0.19" size="0.05"/>
        <body name="RF_SHANK" pos="0 -0.1805 -0.285">
          <joint name="RF_KFE" class="hfe_kfe"/>
          <inertial pos="0.05093 -0.00809 -0.09002" mass="0.79598" fullinertia="0.016665 0.018911 0.002531 -5.4e-05 0.003549 -6.2e-05"/>
          <geom name="RF_KNEE" class="knee" pos="0 0 0"/>
          <geom class="visual" type="box" size="0.0664 0.0415 0.0287" pos="0.06642 0 0"/>
          <geom class="visual" type="capsule" size="0.0175" fromto="0.1 -0.00536 0.0337 0.1 -0.01411 -0.36208"/>
          <geom name="RF_SHANK" class="shank" fromto="0.1 -0.00536 -0.03 0.1 -0.00536 -0.31"/>
          <geom name="RF_FOOT" class="foot" pos="0.1 -0.01411 -0.36208"/>
          <site name="RF_KNEE_probe" class="probe" pos="0 0 0" size="0.071"/>
          <site name="RF_SHANK_probe0" class="probe" pos="0.1 -0.007 -0.11" size="0.03"/>
          <site name="RF_SHANK_probe1" class="probe" pos="0.1 -0.011 -0.24" size="0.03"/>
          <site name="RF_FOOT_site" pos="0.1 -0.01411 -0.36208" size="0.01"/>
        </body>
      </body>
    </body>
    <body name="LH_HIP" pos="-0.304 0.109 0">
      <joint name="LH_HAA" class="haa" range="-0.7854 0.6109"/>
      <inertial pos="-0.03505 -0.00123 0" mass="0.36586" fullinertia="0.000239 0.000558 0.000443 -3e-06 -0 0"/>
      <geom class="visual" type="cylinder" size="0.05375 0.06" pos="-0.06 0 0" zaxis="1 0 0"/>
      <body name="LH_THIGH" pos="-0.069 0.006 0">
        <joint name="LH_HFE" class="hfe_kfe"/>
        <inertial pos="9e-05 0.09051 -0.14019" mass="5.13220" fullinertia="0.107959 0.10488 0.013933 -0.000281 -0.000242 0.020059"/>
        <geom class="visual" type="box" size="0.0465 0.0315 0.1425" pos="0 0.09513 -0.1425"/>
        <geom class="visual" type="cylinder" size="0.07 0.0416" pos="0 0.1052 0" zaxis="0 1 0"/>
        <site name="LH_THIGH_probe0" class="probe" pos="0 0.095 -0.09" size="0.05"/>
        <site name="LH_THIGH_probe1" class="probe" pos="0 0.095 -0.19" size="0.05"/>
        <body name="LH_SHANK" pos="-0 0.1805 -0.285">
          <joint name="LH_KFE" class="hfe_kfe"/>
          <inertial pos="-0.05093 0.00809 -0.09002" mass="0.79598" fullinertia="0.016665 0.018911 0.002531 -5.4e-05 -0.003549 6.2e-05"/>
          <geom name="LH_KNEE" class="knee" pos="0 0 0"/>
          <geom class="visual" type="box" size="0.0664 0.0415 0.0287" pos="-0.06642 0 0"/>
          <geom class="visual" type="capsule" size="0.0175" fromto="-0.1 0.00536 0.0337 -0.1 0.01411 -0.36208"/>
          <geom name="LH_SHANK" class="shank" fromto="-0.1 0.00536 -0.03 -0.1 0.00536 -0.31"/>
          <geom name="LH_FOOT" class="foot" pos="-0.1 0.01411 -0.36208"/>
          <site name="LH_KNEE_probe" class="probe" pos="0 0 0" size="0.071"/>
          <site name="LH_SHANK_probe0" class="probe" pos="-0.1 0.007 -0.11" size="0.03"/>
          <site name="LH_SHANK_probe1" class="probe" pos="-0.1 0.011 -0.24" size="0.03"/>
          <site name="LH_FOOT_site" pos="-0.1 0.01411 -0.36208" size="0.01"/>
        </body>
      </body>
    </body>
    <body name="RH_HIP" pos="-0.304 -0.109 0">
      <joint name="RH_HAA" class="haa" range="-0.6109 0.7854"/>
      <inertial pos="-0.03505 0.00123 0" mass="0.36586" fullinertia="0.000239 0.000558 0.000443 3e-06 -0 -0"/>
      <geom class="visual" type="cylinder" size="0.05375 0.06" pos="-0.06 0 0" zaxis="1 0 0"/>
      <body name="RH_THIGH" pos="-0.069 -0.006 0">
        <joint name="RH_HFE" class="hfe_kfe"/>
        <inertial pos="9e-05 -0.09051 -0.14019" mass="5.13220" fullinertia="0.107959 0.10488 0.013933 0.000142 -0.000403 -0.020059"/>
        <geom class="visual" type="box" size="0.0465 0.0315 0.1425" pos="0 -0.09513 -0.1425"/>
        <geom class="visual" type="cylinder" size="0.07 0.0416" pos="0 -0.1052 0" zaxis="0 1 0"/>
        <site name="RH_THIGH_probe0" class="probe" pos="0 -0.095 -0.09" size="0.05"/>
        <site name="RH_THIGH_probe1" class="probe" pos="0 -0.095 -0.19" size="0.05"/>
        <body name="RH_SHANK" pos="0 -0.1805 -0.285">
          <joint name="RH_KFE" class="hfe_kfe"/>
          <inertial pos="-0.05093 -0.00809 -0.09002" mass="0.79598" fullinertia="0.016665 0.018911 0.002531 5.4e-05 -0.003549 -6.2e-05"/>
          <geom name="RH_KNEE" class="knee" pos="0 0 0"/>
          <geom class="visual" type="box" size="0.0664 0.0415 0.0287" pos="-0.06642 0 0"/>
          <geom class="visual" type="capsule" size="0.0175" fromto="-0.1 -0.00536 0.0337 -0.1 -0.01411 -0.36208"/>
          <geom name="RH_SHANK" class="shank" fromto="-0.1 -0.00536 -0.03 -0.1 -0.00536 -0.31"/>
          <geom name="RH_FOOT" class="foot" pos="-0.1 -0.01411 -0.36208"/>
          <site name="RH_KNEE_probe" class="probe" pos="0 0 0" size="0.071"/>
          <site name="RH_SHANK_probe0" class="probe" pos="-0.1 -0.007 -0.11" size="0.03"/>
          <site name="RH_SHANK_probe1" class="probe" pos="-0.1 -0.011 -0.24" size="0.03"/>
          <site name="RH_FOOT_site" pos="-0.1 -0.01411 -0.36208" size="0.01"/>
        </body>
      </body>
    </body>
  </body>
  </worldbody>

  <actuator>
    <motor name="LF_HAA" joint="LF_HAA" class="anymal_d"/>
    <motor name="LF_HFE" joint="LF_HFE" class="anymal_d"/>
    <motor name="LF_KFE" joint="LF_KFE" class="anymal_d"/>
    <motor name="RF_HAA" joint="RF_HAA" class="anymal_d"/>
    <motor name="RF_HFE" joint="RF_HFE" class="anymal_d"/>
    <motor name="RF_KFE" joint="RF_KFE" class="anymal_d"/>
    <motor name="LH_HAA" joint="LH_HAA" class="anymal_d"/>
    <motor name="LH_HFE" joint="LH_HFE" class="anymal_d"/>
    <motor name="LH_KFE" joint="LH_KFE" class="anymal_d"/>
    <motor name="RH_HAA" joint="RH_HAA" class="anymal_d"/>
    <motor name="RH_HFE" joint="RH_HFE" class="anymal_d"/>
    <motor name="RH_KFE" joint="RH_KFE" class="anymal_d"/>
  </actuator>

  <keyframe>
    <key name="stand" qpos="0 0 0.6 1 0 0 0  0 0.4 -0.8  0 0.4 -0.8  0 -0.4 0.8  0 -0.4 0.8"/>
  </keyframe>
</mujoco>
