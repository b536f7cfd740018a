<!--
  A cart on a rail with a pendulum on a hinge, driven by a cart force and a hinge torque
  ("twist", N m), with an unused actuator first: the test model of inputs by name.
  Otherwise as cart_pole.xml: the test model of the equation-level check
  (tests/cart_pole.py holds its analytic models, correct and deliberately wrong).
  Cart: slide joint along x with viscous damping c_x = 0.3 N s/m, mass 1.2 kg, driven by a
  force F (actuator "push", 1 N per unit ctrl). Pole: hinge about +y at the cart's centre
  with viscous damping c_t = 0.05 N m s/rad; COM lz = -0.35 m along the pole's z axis (below
  the hinge at theta = 0), mass 0.4 kg, inertia about the COM 0.012 kg m^2 about y.
  No contacts (the rail is the slide joint), SI units.
-->
<mujoco model="cart_pole_two_inputs">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="cart" pos="0 0 0">
      <joint name="slide" type="slide" axis="1 0 0" damping="0.3"/>
      <inertial pos="0 0 0" mass="1.2" diaginertia="0.01 0.01 0.01"/>
      <geom name="cart_box" type="box" size="0.1 0.05 0.03" contype="0" conaffinity="0"/>
      <body name="pole" pos="0 0 0">
        <joint name="hinge" type="hinge" axis="0 1 0" damping="0.05"/>
        <inertial pos="0 0 -0.35" mass="0.4" diaginertia="0.012 0.012 0.012"/>
        <geom name="pole_rod" type="capsule" fromto="0 0 0 0 0 -0.7" size="0.01"
              contype="0" conaffinity="0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <!-- a dummy first: the twin must find its actuators by name, not by position -->
    <motor name="dummy" joint="hinge" gear="1"/>
    <motor name="push" joint="slide" gear="1"/>
    <motor name="twist" joint="hinge" gear="1"/>
  </actuator>
</mujoco>
