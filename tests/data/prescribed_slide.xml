<mujoco model="prescribed_slide">
  <!-- a hinge with a spring carrying a body on a slide whose position is prescribed (an input of
       the analytic model): the hinge's inertia I_a + I_b + m_b s^2 depends on the input s -->
  <option gravity="0 0 0"/>
  <worldbody>
    <body name="arm">
      <joint name="hinge" type="hinge" axis="0 0 1" stiffness="2.0"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/>
      <body name="slider">
        <joint name="slide" type="slide" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.01 0.01 0.01"/>
      </body>
    </body>
  </worldbody>
</mujoco>
