<!--
  VARIANT offset_pendulum: pendulum COM moved 2 cm off the arm axis: OUTSIDE the analytic model (the derivation assumes the COM on the arm through the joint), kept to show how such a file is reported.
  EXPECTED: outside (a demonstration of the premise check: the report shows it as outside, as expected)
  (copied from ../shell_pendulum.xml; only the numbers named here differ)

  Pendulum-driven ball robot, forward motion only (planar twin).

  Source: T. Ylikorpi, A. Halme, P. Forsman, "Unified representation of
  decoupled dynamic models for pendulum-driven ball-shaped robots" (ECMS 2014),
  Appendix 1 and the GimBall parameters of its simulation section:
    M1 = 3.294 kg, M2 = 1.795 kg, R = 0.226 m, e = 0.065 m,
    J1 = 0.0633 kg m^2, J2 = 0.0074 kg m^2, c1 = 0.02 N m s/rad,
    c2 = 0.2 N m s/rad, g = 9.81 m/s^2.

  Convention: seen from the front (observer at -y), x right, z up; both hinges
  turn about world -y, so positive angles are counter-clockwise as in the
  paper's Fig. 1.  The analytic models read every number below from this file.

  Modelling device: rolling without slip, x = -R theta, is a joint equality
  between the shell's slide and hinge joints (MuJoCo has no rolling joint).
  The equality is solved as a near-hard constraint: solimp 0.9999 (the largest
  impedance MuJoCo allows) and solref "-4e6 -4000", a direct stiffness k and
  damping b per unit effective mass (critically damped, b = 2 sqrt(k)).  Its
  violation is about (1 - d) a0 / (d k), a0 the unconstrained acceleration of
  x + R theta: below 1e-9 m here; the report measures it.  The constraint's
  own dynamics has eigenvalue -sqrt(k) = -2000 1/s, so sqrt(k) dt = 1 at the
  0.5 ms step, well inside RK4's stability region.
-->
<mujoco model="offset_pendulum">
  <compiler angle="radian" autolimits="true"/>

  <!-- RK4 is fourth order for this tree. -->
  <option timestep="0.0005" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" mass="0" group="1"/>
    </default>
    <default class="rolling_axis">
      <joint axis="0 -1 0"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 -3 3" dir="0 1 -1"/>
    <geom name="floor" type="plane" size="20 2 0.05" rgba="0.85 0.85 0.8 1" contype="0" conaffinity="0"/>
    <body name="shell" pos="0 0 0.226">
      <joint name="shell_x" type="slide" axis="1 0 0"/>
      <!-- damping = c1: viscous torque on the shell's absolute rotation (ground reference). -->
      <joint name="shell_roll" class="rolling_axis" type="hinge" damping="0.02"/>
      <!-- M1 and J1 (thin-shell-like ball, same inertia about every axis through its centre). -->
      <inertial pos="0 0 0" mass="3.294" diaginertia="0.0633 0.0633 0.0633"/>
      <!-- radius R; visual only (contacts are off): the rolling coupling below carries R. -->
      <geom name="shell_surface" class="visual" type="sphere" size="0.226" rgba="0.3 0.5 0.9 0.25"/>
      <geom name="shell_marker" class="visual" type="capsule" fromto="0 0 0  0 0 0.2" size="0.008" rgba="0.1 0.2 0.6 1"/>
      <body name="pendulum">
        <!-- damping = c2: viscous torque in the pendulum joint (pendulum relative to shell). -->
        <joint name="pendulum_hinge" class="rolling_axis" type="hinge" damping="0.2"/>
        <!-- M2, COM at e = 0.065 m below the joint, J2 about the COM (rolling axis = body y). -->
        <inertial pos="0.02 0 -0.065" mass="1.795" diaginertia="0.0074 0.0074 0.0074"/>
        <geom name="pendulum_arm" class="visual" type="capsule" fromto="0 0 0  0 0 -0.065" size="0.01" rgba="0.8 0.3 0.2 1"/>
        <geom name="pendulum_bob" class="visual" type="sphere" pos="0 0 -0.065" size="0.03" rgba="0.8 0.3 0.2 1"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- shell_x = -R * shell_roll, R = 0.226 m (must equal the shell_surface radius). -->
    <joint name="rolling" joint1="shell_x" joint2="shell_roll" polycoef="0 -0.226 0 0 0"
           solref="-4e6 -4000" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>

  <actuator>
    <!-- tau: torque on the pendulum relative to the shell, N m per unit ctrl. -->
    <motor name="pendulum_motor" joint="pendulum_hinge" gear="1"/>
  </actuator>
</mujoco>
