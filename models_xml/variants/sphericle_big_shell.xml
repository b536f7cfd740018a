<!--
  VARIANT big_shell: shell radius rho = 0.25 m instead of 0.15 m and shell mass M_s = 2.0 kg
  instead of 1.0 kg (thin-shell inertia 2/3 M_s rho^2 = 0.083333 kg m^2); cart unchanged (2 kg,
  same inertia) with its COM 0.15 m below the centre (h = 0.10 m); drive gear -rho = -0.25;
  shell body starts resting at z = rho = 0.25 m; wheel decoration moved to the new inner surface.
  (copied from ../sphericle.xml; only the numbers named here differ, and the timestep
  stays 1e-4 s, at which this variant's whole turning run is far within the 1e-4 m aim; the parameter
  list below is this variant's, the measured numbers quoted are the default model's)

  The Sphericle: a spherical shell rolling on the floor, driven by an inner
  differential-drive cart whose wheels roll on the shell's inner surface.

  Source: C. Camicia, F. Conticelli and A. Bicchi, "Nonholonomic kinematics
  and dynamics of the Sphericle", Proc. IEEE/RSJ International Conference on
  Intelligent Robots and Systems (IROS), 2000 (kinematics eqs. 1-3, dynamics
  sec. 3, linearized longitudinal model eq. 18). The paper
  gives NO numbers: every physical number below is OUR OWN plausible choice
  (a 50 cm ball with a 2 kg cart), not the paper's.

  Parameter set (ours), SI units, radians:
    shell radius        rho  = 0.25 m            (geom "shell_surface" size; VARIANT)
    shell mass          M_s  = 2.0 kg            (shell <inertial> mass; VARIANT)
    shell inertia       I_s  = 2/3 M_s rho^2 = 0.083333 kg m^2 (thin shell, paper sec. 3)
    cart mass           M_u  = 2.0 kg            (cart <inertial> mass)
    cart COM offset     h    = 0.10 m from the shell surface along the radius (VARIANT),
                        i.e. the COM lies rho - h = 0.15 m below the shell centre
                        (cart <inertial> pos; paper's eq. 18 uses h, sec. 3.1 uses h = 0)
    cart inertia        I_u  = diag(0.0030, 0.0049, 0.0067) kg m^2 about the COM, in the
                        cart frame (x forward, y wheel axle, z radial, pointing to the
                        shell centre) - a 0.16 x 0.12 x 0.06 m box of 2 kg
    wheel radius        r_w  = 0.03 m, track b = 0.10 m (decoration geoms "wheel_left",
                        "wheel_right"; massless: the wheels only define the mechanism)

  Modelling devices (the analytic model's constraints are real mechanics here):
  * Floor rolling (paper: v_Px = v_Py = 0) and no spin about the vertical
    (paper: omega_sz = 0): frictional sphere-plane contact with condim 4
    (sliding + torsional friction). Sliding mu = 1.0, torsional 0.05 m (the
    torque needed to keep the shell from spinning is u_tau ~ 1e-3 N m against a
    max of 0.05 m x 29 N). Stiff contact solref timeconst 2 ms (>= 2 timesteps),
    and the noslip post-solver removes the slip of the soft friction cones, so
    that rolling is exact up to the solver tolerance (measured while driving:
    contact-point slip < 1e-7 m/s, spin rate ~1e-9 rad/s). The normal
    penetration (7.4e-7 m) shortens the rolling radius by half of it; the
    harness measures and reports it.
  * The cart rides on the inner surface on two wheels: its motion relative to
    the shell is a rotation about the shell centre. This is written as a BALL
    joint "cart_ball" at the shell centre (its qvel is the cart's angular
    velocity relative to the shell, in the cart frame: [w_ux, w_uy, w_uz]).
    The wheels' no-side-slip constraint (paper eq. 14: w_ux = 0) is a VELOCITY
    actuator "no_side_slip" on the x axis of that ball joint, written as a
    <general> actuator with gain 0 and affine bias -kv * velocity, i.e. the
    velocity servo with ctrl held at 0 but independent of ctrl altogether:
    a per-axis viscous damper of kv = 1e6 N m s/rad,
    integrated implicitly by the implicitfast integrator (unconditionally
    stable). Residual side-slip rate ~ (lateral torque)/kv, measured < 1e-6
    rad/s; the harness reports it. It is NOT a drive input.
    Caveat of this device: the damper's torque lives in w_ux, and implicitfast's
    implicit damping enters the velocity update but not the contact solve. A
    release from rest with a lateral load (w_ux = 0, damper torque 0) therefore
    under-estimates the floor friction for ~10 steps (contact slip 7.3e-4 m/s);
    the harness starts every run with the damper preloaded at its steady rate
    w_ux = -tau/kv (~6e-7 rad/s), which removes it (notes/sphericle.md).
  * Drive: the wheels' forward force u_f and turning torque u_tau act between
    shell and cart. Their net effect on the pair is a torque about the cart's
    axle (y) of -rho*u_f (the tangential wheel force u_f at the contact point
    rho below the centre; the force itself passes into the ball joint) and a
    torque u_tau about the cart's radial axis (z):
      drive_forward: ctrl = u_f  [N],   gear (0, -rho, 0) = (0, -0.25, 0): positive = forward (+x_cart)
      drive_turn:    ctrl = u_tau [N m], gear (0, 0, 1):   positive = turn left (+z_cart)
    Wheel motor mapping (not simulated separately): with wheel torques
    tau_R, tau_L, u_f = (tau_R + tau_L)/r_w and u_tau = (tau_R - tau_L) b/(2 r_w).
  Timestep 1e-4 s: implicitfast is first order and the floor track error
  against the analytic model is proportional to dt; for this variant 1e-4 s keeps
  the whole turning run within the 1e-4 m aim (see notes/sphericle.md); solref timeconst
  2 ms stays >= 2 dt for every timestep of the convergence study (<= 1e-3 s) and
  >= 4 dt (required by the loader: the step-doubled run at 2 dt must not be
  clamped). The drive gears must be (0, +-rho, 0) and (0, 0, +-1): ctrl is then
  exactly (u_f, u_tau) of the paper's F-bar (the loader refuses other gears).
  Note: the paper's F-bar = [0 0 rho 0; 0 0 0 1]^T has the opposite sign on
  u_f for this (forward = +x_cart) convention; see the errata table.
-->
<mujoco model="sphericle_big_shell">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>

  <option timestep="0.0001" integrator="implicitfast" cone="elliptic" impratio="1"
          noslip_iterations="30" noslip_tolerance="1e-12" tolerance="1e-12" iterations="100"
          gravity="0 0 -9.81"/>

  <default>
    <default class="decor">
      <geom contype="0" conaffinity="0" mass="0" group="1"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".2 .3 .4" rgb2=".3 .4 .5"
             width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.1"/>
    <material name="shell" rgba="0.6 0.8 1.0 0.25"/>
    <material name="cart" rgba="0.8 0.3 0.2 1"/>
    <material name="wheel" rgba="0.1 0.1 0.1 1"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="5 5 0.1" material="grid" condim="4"
          friction="1.0 0.05 0" solref="0.002 1" solimp="0.99 0.999 0.0001"/>
    <body name="shell" pos="0 0 0.25">
      <freejoint name="shell_free"/>
      <!-- VARIANT thin shell: I_s = 2/3 M_s rho^2 = 2/3 * 2.0 * 0.25^2 = 0.083333 -->
      <inertial pos="0 0 0" mass="2.0" diaginertia="0.083333333333 0.083333333333 0.083333333333"/>
      <geom name="shell_surface" type="sphere" size="0.25" material="shell" condim="4"
            friction="1.0 0.05 0" solref="0.002 1" solimp="0.99 0.999 0.0001"/>
      <body name="cart" pos="0 0 0">
        <!-- ball joint at the shell centre: relative rotation of cart w.r.t. shell -->
        <joint name="cart_ball" type="ball" pos="0 0 0"/>
        <!-- VARIANT: COM rho - h = 0.15 m below the shell centre (h = 0.10 m) -->
        <inertial pos="0 0 -0.15" mass="2.0" diaginertia="0.0030 0.0049 0.0067"/>
        <geom name="cart_body" class="decor" type="box" pos="0 0 -0.15"
              size="0.08 0.06 0.03" material="cart"/>
        <!-- wheels r_w = 0.03 at y = +-b/2 = +-0.05, touching the inner surface:
             centre at radius sqrt(0.25^2 - 0.05^2) - 0.03 = 0.2149 below the centre (VARIANT) -->
        <geom name="wheel_left" class="decor" type="cylinder" pos="0 0.05 -0.2149"
              zaxis="0 1 0" size="0.03 0.008" material="wheel"/>
        <geom name="wheel_right" class="decor" type="cylinder" pos="0 -0.05 -0.2149"
              zaxis="0 1 0" size="0.03 0.008" material="wheel"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- u_f [N]: torque -rho*u_f about the cart axle (ball-joint y axis); VARIANT rho = 0.25 -->
    <motor name="drive_forward" joint="cart_ball" gear="0 -0.25 0 0 0 0" ctrlrange="-5 5"/>
    <!-- u_tau [N m]: torque about the cart's radial axis (ball-joint z axis) -->
    <motor name="drive_turn" joint="cart_ball" gear="0 0 1 0 0 0" ctrlrange="-1 1"/>
    <!-- modelling device, not an input: wheels' no-side-slip, w_ux = 0, as a stiff
         per-axis viscous damper torque = -kv * w_ux (gain 0: independent of ctrl,
         so the model is the same whatever its ctrl slider says; affine bias
         -kv * velocity, differentiated by implicitfast) -->
    <general name="no_side_slip" joint="cart_ball" gear="1 0 0 0 0 0" gainprm="0"
             biastype="affine" biasprm="0 0 -1e6"/>
  </actuator>

  <sensor>
    <!-- measurement device, not physics (no physical value of the model depends on it):
         the shell-floor contact's count and force per step, read by the harness from
         mujoco.rollout's sensor data (the same numbers as mj_contactForce: floor first,
         shell second, contact frame: normal, two tangential, torsional moment) -->
    <contact name="floor_contact" geom1="floor" geom2="shell_surface" data="found force torque" num="1"/>
  </sensor>
</mujoco>
