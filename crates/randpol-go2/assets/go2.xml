<!--
  Unitree Go2 for randpol, written for this project.

  Masses, inertias, link offsets, joint ranges and collision-shape sizes are
  the published Go2 numbers (Unitree's Go2 description files and
  datasheet). Everything else here is a choice made for learning
  velocity tracking fast on CPU; the reasons sit next to each choice.

  Names matter: crates/randpol-go2/src/model.rs refers to every body, joint,
  geom, site, actuator and keyframe below by name and fails loudly if one is
  missing, so rename in both places at once.
-->
<mujoco model="go2">
  <compiler angle="radian" autolimits="true"/>

  <!--
    timestep 0.005: the task's physics step (docs/task.md, Overview: 200 Hz, four
    per policy step).

    implicitfast: velocity-dependent forces (joint damping) are integrated
    implicitly, so more damping or stiffer gains later cannot make the 5 ms
    step unstable; "fast" drops the Coriolis part of that derivative, which
    costs time and matters little here. On this model it measured the same
    standing result and speed as the default Euler.

    pyramidal cone + impratio 100: at MuJoCo's default impratio of 1 the
    soft friction constraint lets a loaded foot creep. Measured on this
    model, standing 5 s under the task's PD law (kp 25, kd 0.5): impratio 1
    lets the feet splay 39 mm and the base sink to 0.262 m; impratio 100
    cuts the creep to 2 mm and the base stays at 0.285 m, within 1 mm and
    0.1 N per foot of an elliptic cone at impratio 100 (the accurate, and
    Menagerie's, setting), whose solver took about twice the time per step
    in an open-loop trot. The trot's forward speed agreed between the two
    cones within 0.05 m/s. The price against impratio 1 is about 20% more
    time per step (more Newton iterations); impratio 10 sits in between
    (13 mm creep). examples/physics_options.rs reruns the comparison.

    Newton with MuJoCo's default caps (100 iterations, 50 line-search
    steps): it converges in about 5 iterations here (at most 14 in the
    trot), so the caps cost nothing. Lower caps are not a free speed-up:
    with impratio 100, capping at 4 (pyramidal) or 10 (elliptic) iterations
    made the standing robot collapse, and at impratio 1 a cap of 1 made the
    simulation blow up.
  -->
  <option timestep="0.005" integrator="implicitfast" cone="pyramidal" impratio="100"
          solver="Newton"/>

  <!--
    What only the pictures use (randpol play, randpol bench render); none of
    it reaches the physics. offwidth/offheight bound the offscreen frame
    (1280x720 at most). No shadow maps and plain 1-sample rendering: on
    Mesa's software GL (llvmpipe) on 2 cores, shadows and 4x multisampling
    cost more than the whole rest of a frame (docs/rendering.md).
  -->
  <!--
    MuJoCo scales the clipping planes (map znear/zfar) by the model's
    extent; left to be computed, the rough variant's 160 m heightfield would
    push the near plane past the follow camera's 1.7 m and clip the robot
    away. Pinned to the robot's size, the planes are the same on both
    terrains. Only the renderer reads extent and center.
  -->
  <statistic extent="1.5" center="0 0 0.3"/>

  <visual>
    <global offwidth="1280" offheight="720" azimuth="150" elevation="-20"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
    <map znear="0.02" zfar="40"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.92 0.95 1"
             width="64" height="64"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.32 0.36 0.4" rgb2="0.42 0.46 0.5"
             mark="edge" markrgb="0.6 0.63 0.66" width="256" height="256"/>
    <material name="ground" texture="grid" texrepeat="2 2" texuniform="true"/>
    <material name="go2_body" rgba="0.18 0.19 0.21 1"/>
  </asset>

  <default>
    <default class="go2">
      <!--
        armature 0.01 stands in for the motor rotors, which have no bodies
        here; frictionloss 0.2 and damping 0.1 are unitree_mujoco's values
        (docs/task.md, Overview).
      -->
      <joint damping="0.1" armature="0.01" frictionloss="0.2"/>
      <!--
        Only robot-ground contacts exist. MuJoCo pairs two geoms when either
        one's contype shares a bit with the other's conaffinity: robot geoms
        (contype 0, conaffinity 1) never pair with each other, and the floor
        (contype 1, conaffinity 0) pairs with every robot geom. Collision
        detection then stays cheap, and legs brushing each other (rare in a
        trot) cost no solver rows.

        priority 1 makes the robot geom's own friction, condim, solref and
        solimp define every robot-ground contact (MuJoCo otherwise mixes the
        two geoms' values). Friction and restitution can then be randomized
        on the robot alone while one terrain is shared by every env.

        condim 3: sliding friction only, no torsional or rolling resistance
        (as in a plain rigid-body contact), with 4 pyramid rows per contact
        instead of condim 6's 10. solref and solimp stay at MuJoCo's defaults,
        a stiff contact: a standing foot sinks under 0.1 mm, against the
        17 mm of Menagerie's deliberately softened feet, which would lower
        the standing height and blur foot-contact timing.
        friction 0.8 is a nominal value; domain randomization overrides it.
      -->
      <geom contype="0" conaffinity="1" priority="1" condim="3" friction="0.8 0.005 0.0001"
            material="go2_body"/>
      <motor ctrlrange="-23.7 23.7"/>
      <site size="0.01"/>

      <default class="hip">
        <joint axis="1 0 0" range="-1.0472 1.0472"/>
      </default>
      <default class="front_thigh">
        <joint axis="0 1 0" range="-1.5708 3.4907"/>
      </default>
      <default class="rear_thigh">
        <joint axis="0 1 0" range="-0.5236 4.5379"/>
      </default>
      <default class="calf">
        <joint axis="0 1 0" range="-2.7227 -0.83776"/>
        <motor ctrlrange="-45.43 45.43"/>
      </default>
      <default class="foot">
        <geom type="sphere" size="0.022" pos="-0.002 0 -0.213"/>
      </default>
      <!--
        The upper calf shell, the same on all four legs. The published model
        gives the front-left one a 1 mm thinner radius and a slightly
        different tilt; a mirror-symmetric robot is the better modelling
        choice and the difference is far below anything the task can feel.
      -->
      <default class="calf_upper">
        <geom type="cylinder" size="0.013 0.06" pos="0.01 0 -0.06" euler="0 -0.2 0"/>
      </default>
      <default class="calf_lower">
        <geom type="cylinder" size="0.011 0.0325" pos="0.02 0 -0.148" euler="0 0.05 0"/>
      </default>
      <default class="thigh_geom">
        <!-- A 3.4 x 2.45 x 21.3 cm bar, its long side along the link. -->
        <geom type="box" size="0.017 0.01225 0.1065" pos="0 0 -0.1065"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- A plane needs no size for collisions; the 3rd value only spaces the grid. -->
    <geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="0" material="ground"/>

    <!-- Inertials are principal-axes (quat + diaginertia) as published. -->
    <body name="base" pos="0 0 0.445" childclass="go2">
      <freejoint name="root"/>
      <inertial mass="6.921" pos="0.021112 0 -0.005366"
                quat="-0.000543471 0.713435 -0.00173769 0.700719"
                diaginertia="0.107027 0.0980771 0.0244531"/>
      <geom name="trunk" type="box" size="0.1881 0.04675 0.057"/>
      <geom name="head_upper" type="cylinder" size="0.05 0.045" pos="0.285 0 0.01"/>
      <geom name="head_lower" type="sphere" size="0.047" pos="0.293 0 -0.06"/>
      <site name="imu" pos="-0.02557 0 0.04232"/>

      <!-- Left legs sit at +y, right legs at -y; front at +x, rear at -x. -->
      <body name="FL_hip" pos="0.1934 0.0465 0">
        <inertial mass="0.678" pos="-0.0054 0.00194 -0.000105"
                  quat="0.497014 0.499245 0.505462 0.498237"
                  diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="FL_hip_joint" class="hip"/>
        <geom name="FL_hip_geom" type="cylinder" size="0.046 0.02" pos="0 0.08 0" zaxis="0 1 0"/>
        <body name="FL_thigh" pos="0 0.0955 0">
          <inertial mass="1.152" pos="-0.00374 -0.0223 -0.0327"
                    quat="0.829533 0.0847635 -0.0200632 0.551623"
                    diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="FL_thigh_joint" class="front_thigh"/>
          <geom name="FL_thigh_geom" class="thigh_geom"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial mass="0.241352" pos="0.00629595 -0.000622121 -0.141417"
                      quat="0.710672 0.00154099 -0.00450087 0.703508"
                      diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="FL_calf_joint" class="calf"/>
            <geom name="FL_calf_upper" class="calf_upper"/>
            <geom name="FL_calf_lower" class="calf_lower"/>
            <geom name="FL_foot" class="foot"/>
          </body>
        </body>
      </body>

      <body name="FR_hip" pos="0.1934 -0.0465 0">
        <inertial mass="0.678" pos="-0.0054 -0.00194 -0.000105"
                  quat="0.498237 0.505462 0.499245 0.497014"
                  diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="FR_hip_joint" class="hip"/>
        <geom name="FR_hip_geom" type="cylinder" size="0.046 0.02" pos="0 -0.08 0" zaxis="0 1 0"/>
        <body name="FR_thigh" pos="0 -0.0955 0">
          <inertial mass="1.152" pos="-0.00374 0.0223 -0.0327"
                    quat="0.551623 -0.0200632 0.0847635 0.829533"
                    diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="FR_thigh_joint" class="front_thigh"/>
          <geom name="FR_thigh_geom" class="thigh_geom"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial mass="0.241352" pos="0.00629595 0.000622121 -0.141417"
                      quat="0.703508 -0.00450087 0.00154099 0.710672"
                      diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="FR_calf_joint" class="calf"/>
            <geom name="FR_calf_upper" class="calf_upper"/>
            <geom name="FR_calf_lower" class="calf_lower"/>
            <geom name="FR_foot" class="foot"/>
          </body>
        </body>
      </body>

      <body name="RL_hip" pos="-0.1934 0.0465 0">
        <inertial mass="0.678" pos="0.0054 0.00194 -0.000105"
                  quat="0.505462 0.498237 0.497014 0.499245"
                  diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="RL_hip_joint" class="hip"/>
        <geom name="RL_hip_geom" type="cylinder" size="0.046 0.02" pos="0 0.08 0" zaxis="0 1 0"/>
        <body name="RL_thigh" pos="0 0.0955 0">
          <inertial mass="1.152" pos="-0.00374 -0.0223 -0.0327"
                    quat="0.829533 0.0847635 -0.0200632 0.551623"
                    diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="RL_thigh_joint" class="rear_thigh"/>
          <geom name="RL_thigh_geom" class="thigh_geom"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial mass="0.241352" pos="0.00629595 -0.000622121 -0.141417"
                      quat="0.710672 0.00154099 -0.00450087 0.703508"
                      diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="RL_calf_joint" class="calf"/>
            <geom name="RL_calf_upper" class="calf_upper"/>
            <geom name="RL_calf_lower" class="calf_lower"/>
            <geom name="RL_foot" class="foot"/>
          </body>
        </body>
      </body>

      <body name="RR_hip" pos="-0.1934 -0.0465 0">
        <inertial mass="0.678" pos="0.0054 -0.00194 -0.000105"
                  quat="0.499245 0.497014 0.498237 0.505462"
                  diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="RR_hip_joint" class="hip"/>
        <geom name="RR_hip_geom" type="cylinder" size="0.046 0.02" pos="0 -0.08 0" zaxis="0 1 0"/>
        <body name="RR_thigh" pos="0 -0.0955 0">
          <inertial mass="1.152" pos="-0.00374 0.0223 -0.0327"
                    quat="0.551623 -0.0200632 0.0847635 0.829533"
                    diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="RR_thigh_joint" class="rear_thigh"/>
          <geom name="RR_thigh_geom" class="thigh_geom"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial mass="0.241352" pos="0.00629595 0.000622121 -0.141417"
                      quat="0.703508 -0.00450087 0.00154099 0.710672"
                      diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="RR_calf_joint" class="calf"/>
            <geom name="RR_calf_upper" class="calf_upper"/>
            <geom name="RR_calf_lower" class="calf_lower"/>
            <geom name="RR_foot" class="foot"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!--
    Torque motors (gear 1, so ctrl is joint torque in N m); the env runs the
    PD law itself at every physics step. Listed in the policy's joint order
    (Isaac Lab's: all hips, then all thighs, then all calves, each FL FR RL
    RR), so ctrl[i] is the torque for policy joint i. ctrlrange repeats the
    torque limits as a last guard; the env clips first.
  -->
  <actuator>
    <motor name="FL_hip" joint="FL_hip_joint" class="go2"/>
    <motor name="FR_hip" joint="FR_hip_joint" class="go2"/>
    <motor name="RL_hip" joint="RL_hip_joint" class="go2"/>
    <motor name="RR_hip" joint="RR_hip_joint" class="go2"/>
    <motor name="FL_thigh" joint="FL_thigh_joint" class="go2"/>
    <motor name="FR_thigh" joint="FR_thigh_joint" class="go2"/>
    <motor name="RL_thigh" joint="RL_thigh_joint" class="go2"/>
    <motor name="RR_thigh" joint="RR_thigh_joint" class="go2"/>
    <motor name="FL_calf" joint="FL_calf_joint" class="calf"/>
    <motor name="FR_calf" joint="FR_calf_joint" class="calf"/>
    <motor name="RL_calf" joint="RL_calf_joint" class="calf"/>
    <motor name="RR_calf" joint="RR_calf_joint" class="calf"/>
  </actuator>

  <!--
    "home": the task's default pose (docs/task.md, Actions), legs in qpos order
    FL FR RL RR, each hip thigh calf, with the base level and the lowest foot
    just clear of the floor, so a reset starts without penetration.
  -->
  <keyframe>
    <key name="home"
         qpos="0 0 0.325 1 0 0 0
               0.1 0.8 -1.5
               -0.1 0.8 -1.5
               0.1 1.0 -1.5
               -0.1 1.0 -1.5"/>
  </keyframe>
</mujoco>
