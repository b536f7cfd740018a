"""Compiled zero-order-hold integration (numba): DOP853, DOPRI5 and fixed-step RK4.

The analytic models are integrated under a held input, restarting the
integrator at every hold instant (see ``crossval.signals``).  Doing that with
``scipy.integrate.ode`` costs a Python-level restart per period and a Python
call per right-hand-side evaluation; here both run in compiled code:

* :mod:`.tableaus` -- Dormand-Prince 8(5,3) and 5(4) coefficients and control constants;
* :mod:`.kernels`  -- the numba kernels (Hairer's DOP853/DOPRI5 control, RK4);
* :mod:`.loop`     -- Python entry points :func:`integrate_held`, :class:`PeriodIntegrator`,
  :func:`integrate_period` and :class:`HeldIntegrationError`;
* :mod:`.codegen`  -- numba source from sympy expressions;
* :mod:`.store`    -- the verified disk cache that keeps it (and cached checks): keys, use, pruning.

Importing this package does not compile anything; the kernels are loaded (from
numba's cache, or compiled on a cold one) on first use.
"""
from .loop import (METHODS, HeldIntegrationError, MethodConfig, PeriodIntegrator,
                   integrate_held, integrate_period, method_config)

__all__ = ["METHODS", "HeldIntegrationError", "MethodConfig", "PeriodIntegrator",
           "integrate_held", "integrate_period", "method_config"]
