<!--
  VARIANT heavy_pendulum_contact: the contact twin with pendulum mass M2 = 5.0 kg instead of 1.795 kg (J2 scaled with it to 0.0206 kg m^2).
  (copied from ../shell_pendulum_contact.xml; only the numbers named here differ)

  Pendulum-driven ball robot rolling on a floor through frictional contact
  (3D contact twin of shell_pendulum.xml; no joint trick for rolling).

  Source: T. Ylikorpi, A. Halme, P. Forsman, "Unified representation of
  decoupled dynamic models for pendulum-driven ball-shaped robots" (ECMS 2014);
  GimBall parameters M1 = 3.294 kg, M2 = 1.795 kg, R = 0.226 m, e = 0.065 m,
  J1 = 0.0633 kg m^2, J2 = 0.0074 kg m^2, c1 = 0.02 N m s/rad,
  c2 = 0.2 N m s/rad, g = 9.81 m/s^2.

  The shell is a free body: a sphere of radius R touching the floor plane.
  Rolling without slip comes from the contact alone.  Contact settings and
  why they are what they are:
    * solimp 0.9999: the largest impedance MuJoCo allows, so the contact is
      hard at the acceleration level; the residual (1 - d) = 1e-4 softness
      leaves a steady penetration (1 - d) g / (d k) with k = 1.6e7 1/s^2
      (solref "-1.6e7 -8000" is a direct stiffness k and damping b per unit
      effective mass, critically damped, b = 2 sqrt(k)): about 6e-11 m.  The
      rolling radius (shell centre to contact point, R - penetration / 2) is
      then short by 3e-11 m, which over the 2.6 m of the open-loop run
      accounts for the ~4e-10 m the report measures.
    * timestep 0.25 ms: the friction rows see only the damping b, so RK4
      needs b dt < 2.78; b dt = 2 and sqrt(k) dt = 1 here.  A stiffer contact
      needs a smaller step (penetration and error fall as dt^2).
    * elliptic cone + impratio 100: the friction directions get a 100x
      smaller regularizer than the normal; pyramidal cones would couple
      normal and friction softness.
    * noslip_iterations 4: MuJoCo's post-solve projection that removes the
      residual slip velocity of the soft friction model (creep).  With the
      impratio above the creep is already small: without noslip the open-loop
      error grows from 3.59e-10 to 3.65e-10 m; more iterations change nothing.
    * friction 1: the needed ratio |F_t| / F_n stays below 0.1 here.
    * condim 3: no rolling or torsional friction; the analytic c1 is viscous
      and is the velocity actuator 'shell_rolling_damper' below, not MuJoCo's
      Coulomb-like rolling friction.
  The report measures slip (x - (x0 - R theta_b)) and penetration.
-->
<mujoco model="heavy_pendulum_contact">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.00025" integrator="RK4" gravity="0 0 -9.81" cone="elliptic" impratio="100"
          noslip_iterations="4" noslip_tolerance="1e-12" tolerance="1e-10" iterations="50"/>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" mass="0" group="1"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 -3 3" dir="0 1 -1"/>
    <geom name="floor" type="plane" size="40 4 0.05" rgba="0.85 0.85 0.8 1" contype="0" conaffinity="0"/>
    <body name="shell" pos="0 0 0.226">
      <freejoint name="shell_free"/>
      <!-- M1 and J1 (same inertia about every axis through the centre). -->
      <inertial pos="0 0 0" mass="3.294" diaginertia="0.0633 0.0633 0.0633"/>
      <!-- radius R: the only collision geom; it touches the floor through the pair below. -->
      <geom name="shell_surface" type="sphere" size="0.226" mass="0" contype="0" conaffinity="0" rgba="0.3 0.5 0.9 0.25"/>
      <geom name="shell_marker" class="visual" type="capsule" fromto="0 0 0  0 0 0.2" size="0.008" rgba="0.1 0.2 0.6 1"/>
      <body name="pendulum">
        <!-- damping = c2; axis -y: positive angles counter-clockwise seen from the front. -->
        <joint name="pendulum_hinge" type="hinge" axis="0 -1 0" damping="0.2"/>
        <!-- M2, COM at e = 0.065 m below the joint, J2 about the COM. -->
        <inertial pos="0 0 -0.065" mass="5.0" diaginertia="0.0206 0.0206 0.0206"/>
        <geom name="pendulum_arm" class="visual" type="capsule" fromto="0 0 0  0 0 -0.065" size="0.01" rgba="0.8 0.3 0.2 1"/>
        <geom name="pendulum_bob" class="visual" type="sphere" pos="0 0 -0.065" size="0.03" rgba="0.8 0.3 0.2 1"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <pair name="shell_floor" geom1="floor" geom2="shell_surface" condim="3" friction="1 1"
          solref="-1.6e7 -8000" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </contact>

  <actuator>
    <!-- tau: torque on the pendulum relative to the shell, N m per unit ctrl. -->
    <motor name="pendulum_motor" joint="pendulum_hinge" gear="1"/>
    <!-- c1: viscous torque -c1 * omega on the shell's rotation about the rolling axis
         (shell frame -y), reacting on the world.  A <general> actuator with zero gain and
         affine bias "0 0 -c1" is a pure damper: its ctrl has no effect.  (Free-joint
         damping cannot be used: it would damp the three translations as well.) -->
    <general name="shell_rolling_damper" joint="shell_free" gear="0 0 0 0 -1 0"
             gainprm="0" biastype="affine" biasprm="0 0 -0.02"/>
  </actuator>
</mujoco>
