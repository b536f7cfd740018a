"""Butterfly robot: a ball rolling on the edges of two parallel 8-shaped plates turned by a motor.

Modules
-------
geometry    exact outline delta(beta) = a - b cos 2 beta, normal, ball-centre path, arc lengths,
            rolling rule (derivation in its docstring)
params      Params.from_model: every physical number read from the MJCF, validated
symbolic    sympy kinematics shared by the two models
reduced     model 1: 2-DOF Lagrangian (theta, beta), lambdified right-hand side
excess      model 2: Cartesian excess coordinates, Lagrange multipliers, Baumgarte
sliding     after the traction limit mu R/rho N: sliding phase to the lift-off (N = 0)
integrate   fixed-step RK4 under the zero-order-hold protocol
scenarios   input signals and the PD law (one object feeds both sides)
twin        running the MuJoCo twin and measuring its observables
mjcf_geometry  measured chord ripple of the capsule chain
build_mjcf  generator of models_xml/butterfly.xml (the XML, not this script, is the source)
"""
