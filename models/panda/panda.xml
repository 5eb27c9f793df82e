<!--
  Franka Emika Panda (FER) arm with the Franka Hand, written for cobot-fill.

  This file is the one robot description of the project: MuJoCo loads it (alone, or as the base of the
  work cell built in cobot_fill/sim/scene.py) and Pinocchio loads the very same file
  (cobot_fill/control/dynamics.py). tests/test_model_consistency.py proves that both agree.

  Sources (numbers only; the file itself is ours):
  [1] Franka Emika, "Robot and interface specifications" and "Control parameters documentation"
      (frankaemika.github.io/docs): the modified (Craig) Denavit-Hartenberg table
          joint   a [m]     d [m]    alpha [rad]
            1     0         0.333    0
            2     0         0        -pi/2
            3     0         0.316    pi/2
            4     0.0825    0        pi/2
            5     -0.0825   0.384    -pi/2
            6     0         0        pi/2
            7     0.088     0        pi/2
          flange  0         0.107    0
      the joint position limits q_min/q_max, torque limits 87 (j1-4) and 12 (j5-7) Nm, and the
      Franka Hand: mass 0.73 kg, centre of mass (-0.01, 0, 0.03) m and inertia diag(0.001, 0.0025,
      0.0017) kg m^2 in the flange frame, mounted rotated by -pi/4 about the flange z axis, TCP
      0.1034 m from the flange, 0.08 m maximum opening, 70 N continuous grasp force.
  [2] C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic Identification of the
      Franka Emika Panda Robot With Retrieval of Feasible Parameters Using Penalty-Based
      Optimization", IEEE RA-L 4(4), 2019, supplementary material tables VIII and IX: link masses,
      centres of mass in the DH link frames and barycentric inertia tensors of links 1-7
      (fullinertia order here: Ixx Iyy Izz Ixy Ixz Iyz). Link 1's centre-of-mass z is not
      identifiable (link 1 only turns about its own z axis); Gaz et al. report 0 and so do we.

  Body frames are the DH frames: body i sits at (a, -d sin(alpha), d cos(alpha)) in body i-1, rotated
  by alpha about x, and joint i turns about the body's z axis (modified DH: T = Rx(alpha) Tx(a) Rz(q) Tz(d)).

  Choices of ours (no published source; the Pinocchio side reads the same values from this file):
  joint armature (reflected rotor inertia) 0.1 kg m^2 on j1-4 and 0.05 on j5-7, viscous joint damping
  0.5 N m s/rad on j1-4 and 0.2 on j5-7, finger mass 0.015 kg each (subtracted from the hand's 0.73 kg),
  and the collision geometry: capsules around the links, boxes for the hand and fingers. The fingers are
  thin custom plates (5 mm x 20 mm x 55 mm), like the paper's modified fingers: with Franka's 17 mm thick
  pads, a held item's fingers hit its neighbours when it is slid against them. Robot geoms
  collide with the world but not with each other (contype 2 / conaffinity 1).
-->
<mujoco model="panda">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <default class="panda">
      <joint type="hinge" axis="0 0 1"/>
      <geom type="capsule" contype="2" conaffinity="1" condim="3" friction="0.6 0.005 0.0001"
            rgba="0.92 0.92 0.95 1"/>
      <default class="big_joint">
        <joint armature="0.1" damping="0.5"/>
      </default>
      <default class="small_joint">
        <joint armature="0.05" damping="0.2"/>
      </default>
      <default class="finger">
        <joint type="slide" range="0 0.04" armature="0.01" damping="2"/>
        <geom type="box" condim="4" friction="1.5 0.02 0.0001" solref="0.004 1" solimp="0.95 0.99 0.001"
              rgba="0.2 0.2 0.22 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="link0" childclass="panda">
      <inertial pos="-0.041 0 0.05" mass="0.63" diaginertia="0.0032 0.0039 0.0043"/>
      <geom name="link0_col" type="cylinder" pos="-0.035 0 0.07" size="0.095 0.07" rgba="0.2 0.2 0.22 1"/>
      <body name="link1" pos="0 0 0.333">
        <inertial pos="0.003875 0.002081 0" mass="4.970684"
                  fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169"/>
        <joint name="joint1" class="big_joint" range="-2.8973 2.8973"/>
        <geom name="link1_col" fromto="0 0 -0.143 0 0 0" size="0.06"/>
        <body name="link2" quat="0.70710678 -0.70710678 0 0">
          <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926"
                    fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704"/>
          <joint name="joint2" class="big_joint" range="-1.7628 1.7628"/>
          <geom name="link2_col" fromto="0 0 0 0 -0.137 0" size="0.06"/>
          <geom name="link2_shoulder_col" fromto="0 0 -0.07 0 0 0.07" size="0.06"/>
          <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0">
            <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604"
                      fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805"/>
            <joint name="joint3" class="big_joint" range="-2.8973 2.8973"/>
            <geom name="link3_col" fromto="0 0 -0.179 0 0 -0.049" size="0.06"/>
            <geom name="link3_elbow_col" fromto="0.0825 -0.06 0 0.0825 0.06 0" size="0.055"/>
            <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0">
              <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895"
                        fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641"/>
              <joint name="joint4" class="big_joint" range="-3.0718 -0.0698"/>
              <geom name="link4_col" fromto="0 0 0 -0.0825 0.101 0" size="0.055"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0">
                <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946"
                          fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229"/>
                <joint name="joint5" class="small_joint" range="-2.8973 2.8973"/>
                <geom name="link5_col" fromto="0 0 -0.283 0 0 -0.053" size="0.05"/>
                <geom name="link5_wrist_col" fromto="0 -0.07 0 0 0.06 0" size="0.05"/>
                <body name="link6" quat="0.70710678 0.70710678 0 0">
                  <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555"
                            fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341"/>
                  <joint name="joint6" class="small_joint" range="-0.0175 3.7525"/>
                  <geom name="link6_col" fromto="0 0 0 0.088 0 0" size="0.05"/>
                  <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0">
                    <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522"
                              fullinertia="0.012516 0.010027 0.004815 -0.000428 -0.001196 -0.000741"/>
                    <joint name="joint7" class="small_joint" range="-2.8973 2.8973"/>
                    <geom name="link7_col" fromto="0 0 0 0 0 0.083" size="0.045"/>
                    <site name="flange" pos="0 0 0.107" size="0.005" rgba="1 0 0 1"/>
                    <body name="hand" pos="0 0 0.107" quat="0.9238795325112867 0 0 -0.3826834323650898">
                      <!-- Franka's hand inertial is given in the flange frame; the inertial quat turns the
                           principal axes back by +pi/4 so they are the flange axes. -->
                      <inertial pos="-0.00707107 -0.00707107 0.03" quat="0.9238795325112867 0 0 0.3826834323650898"
                                mass="0.70" diaginertia="0.001 0.0025 0.0017"/>
                      <geom name="hand_col" type="box" pos="0 0 0.03" size="0.025 0.09 0.028"
                            rgba="0.92 0.92 0.95 1"/>
                      <site name="tcp" pos="0 0 0.1034" size="0.005" rgba="0 1 0 1"/>
                      <body name="left_finger" pos="0 0 0.0584">
                        <inertial pos="0 0.0025 0.0275" mass="0.015" diaginertia="4e-6 4e-6 1e-6"/>
                        <joint name="finger_joint1" class="finger" axis="0 1 0"/>
                        <geom name="left_finger_col" class="finger" pos="0 0.0025 0.0275"
                              size="0.010 0.0025 0.0275"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.0584">
                        <inertial pos="0 -0.0025 0.0275" mass="0.015" diaginertia="4e-6 4e-6 1e-6"/>
                        <joint name="finger_joint2" class="finger" axis="0 -1 0"/>
                        <geom name="right_finger_col" class="finger" pos="0 -0.0025 0.0275"
                              size="0.010 0.0025 0.0275"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- The two fingers are coupled mechanically on the real hand. -->
    <joint name="finger_coupling" joint1="finger_joint1" joint2="finger_joint2" polycoef="0 1 0 0 0"
           solref="0.005 1"/>
  </equality>

  <actuator>
    <motor name="joint1" joint="joint1" ctrlrange="-87 87"/>
    <motor name="joint2" joint="joint2" ctrlrange="-87 87"/>
    <motor name="joint3" joint="joint3" ctrlrange="-87 87"/>
    <motor name="joint4" joint="joint4" ctrlrange="-87 87"/>
    <motor name="joint5" joint="joint5" ctrlrange="-12 12"/>
    <motor name="joint6" joint="joint6" ctrlrange="-12 12"/>
    <motor name="joint7" joint="joint7" ctrlrange="-12 12"/>
    <!-- Finger force [N] along each finger's opening axis; negative closes. -->
    <motor name="finger1" joint="finger_joint1" ctrlrange="-70 70"/>
    <motor name="finger2" joint="finger_joint2" ctrlrange="-70 70"/>
  </actuator>
</mujoco>
