"""Numeric code from ``sympy.physics.mechanics`` equations of motion.

A user who derives a model with :class:`sympy.physics.mechanics.KanesMethod`
(possibly nonholonomic: ``u_dependent`` with ``velocity_constraints``) or
:class:`sympy.physics.mechanics.LagrangesMethod` gets a :class:`MechanicsModel`
with a fast right-hand side ``rhs(t, x, u_in, p) -> dx/dt``.

Conventions
-----------
* Kane: the state is ``x = [q, u_ind]`` in the order the caller lists them
  (every coordinate of ``kane.q``, the independent speeds only). The dependent
  speeds are solved numerically from the velocity constraints
  ``A(q, t) u_dep + b(q, u_ind, t) = 0`` at every call.
* Lagrange: the state is ``x = [q, dq/dt]``; Lagrange multipliers, if any,
  are solved for and dropped.
* ``u_in`` holds the specified inputs (dynamic symbols) in the order given,
  ``p`` the parameter values in the order of ``params``; units are those in
  which the user wrote the equations (SI in this project).
* The full systems ``mass_matrix_full * d/dt [q, u] = forcing_full`` are
  lambdified once (numpy, ``cse=True``) and solved numerically
  (:func:`numpy.linalg.solve`) at each call; nothing is solved or simplified
  symbolically here.
* Time derivatives of inputs (they appear when a constraint depends on an
  input: a table spinning at an input rate Omega) are handled by
  ``input_rates``: ``None`` refuses them; ``"supplied"`` appends them to the
  inputs (``u_in = [inputs, d inputs/dt]``, named ``dX/dt``; with
  :class:`crossval.api.ModelSystem` they are computed from the scenario's law,
  see :func:`crossval.core.signals.held_rates`, and drive no actuator);
  ``"held"`` sets them to zero: it is the zero-order hold taken literally, an
  input constant between its sample instants. ``"held"`` is exact for an input
  that really is constant (a table at a set rate) and for an input that enters
  only as a force; it is wrong for a constraint that moves at a changing rate:
  the jumps of the held staircase at the sample instants act on the model as
  impulses it never sees (the spinning-up table of ``examples/turntable``:
  0.36 m off over 10 s with ``"held"``, 1.4e-4 m with ``"supplied"``).

Holonomic configuration constraints are not enforced: every coordinate of
``kane.q`` is integrated; only the velocity constraints given to Kane (their
time derivatives) hold along a solution.

References
----------
T. R. Kane and D. A. Levinson, *Dynamics: Theory and Applications*,
McGraw-Hill, 1985 (generalized speeds, nonholonomic systems).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import sympy as sp
    from sympy.physics import mechanics as me

    from .mechanics_symbols import Symbols

# sympy is imported by the constructors that derive (from_kane, from_lagrange), not with the
# module: a model served by MechanicsModel.cached runs without it.



@dataclass(frozen=True)
class MechanicsModel:
    """A first-order model ``dx/dt = rhs(t, x, u_in, p)`` with named slots.

    Build it with :meth:`from_kane`, :meth:`from_lagrange` or
    :meth:`from_function`, not directly.

    Attributes
    ----------
    state_names : tuple of str
        Names of the state entries (``x = [q, u_ind]`` or ``[q, dq/dt]``).
    n_q : int or None
        Number of coordinates at the head of the state (None if unknown).
    param_names, input_names : tuple of str
        Names of the entries of ``p`` and ``u_in``.
    dependent_names : tuple of str
        Names of the dependent speeds returned by :meth:`dependent_speeds`.
    output_names : tuple of str
        Names of the user-defined observables returned by :meth:`outputs`.
    """

    state_names: tuple[str, ...]
    n_q: int | None
    param_names: tuple[str, ...]
    input_names: tuple[str, ...]
    dependent_names: tuple[str, ...] = ()
    output_names: tuple[str, ...] = ()
    _rhs: Callable = field(repr=False, default=None)
    _dependent: Callable | None = field(repr=False, default=None)
    _outputs: Callable | None = field(repr=False, default=None)
    _mass: Callable | None = field(repr=False, default=None)
    #: the generated module this model's functions come from (from_kane, from_lagrange)
    _source: str | None = field(repr=False, default=None)

    # ------------------------------------------------------------------ use
    def rhs(self, t: float, x, u_in, p) -> np.ndarray:
        """Time derivative of the state.

        Parameters
        ----------
        t : float
            Time (s).
        x : array_like, shape (n_state,)
            State, ordered as :attr:`state_names`.
        u_in : array_like
            Input values, ordered as :attr:`input_names`.
        p : array_like
            Parameter values, ordered as :attr:`param_names`.

        Returns
        -------
        numpy.ndarray, shape (n_state,)
            ``dx/dt``.
        """
        x, u_in, p = self._check(x, u_in, p)
        return np.asarray(self._rhs(float(t), x, u_in, p), dtype=float)

    def dependent_speeds(self, x, u_in, p, t: float | None = None) -> np.ndarray:
        """Dependent speeds solved from the velocity constraints at state ``x``.

        Parameters
        ----------
        x, u_in, p : array_like
            As in :meth:`rhs`.
        t : float, optional
            Time (s); required only if the constraints depend on time explicitly.

        Returns
        -------
        numpy.ndarray, shape (len(dependent_names),)
            Empty for a model without dependent speeds.
        """
        x, u_in, p = self._check(x, u_in, p)
        if self._dependent is None:
            return np.zeros(0)
        return self._dependent(t, x, u_in, p)

    @property
    def has_mass_matrix(self) -> bool:
        """Whether :meth:`mass_matrix` is available (Kane; Lagrange without constraints)."""
        return self._mass is not None

    def mass_matrix(self, t: float, x, u_in, p) -> np.ndarray:
        """The mass matrix of the equations of the independent speeds, at state ``x``.

        For Kane's method the equations ``Fr + Fr* = 0`` of the independent speeds, with the
        dependent speeds' rates eliminated through the differentiated velocity constraints
        (``M_red = k_d,ind + k_d,dep C``, ``C = -A_dep^-1 A_ind``); for Lagrange's the
        matrix of ``d/dt dL/dq' - dL/dq = Q``.  Rows and columns in the order of the state's
        speeds.  Units: those of the equations (kg, kg m, kg m^2 in SI).

        Returns
        -------
        numpy.ndarray, shape (n_speeds, n_speeds)
        """
        if self._mass is None:
            raise ValueError("this model has no mass matrix (from_function, or Lagrange with "
                             "constraints)")
        x, u_in, p = self._check(x, u_in, p)
        return np.asarray(self._mass(float(t), x, u_in, p), dtype=float)

    def outputs(self, t: float, x, u_in, p) -> dict[str, float]:
        """User-defined observables at one state, by name (units as defined)."""
        x, u_in, p = self._check(x, u_in, p)
        if self._outputs is None:
            return {}
        return self._outputs(float(t), x, u_in, p)

    def output_trajectory(self, t, x, u_in, p) -> dict[str, np.ndarray]:
        """Observables along a trajectory.

        Parameters
        ----------
        t : array_like, shape (N,)
            Sample times (s).
        x : array_like, shape (N, n_state)
            States at the samples.
        u_in : array_like, shape (N, n_inputs)
            Inputs held at the samples.
        p : array_like
            Parameters.

        Returns
        -------
        dict of str to numpy.ndarray, each of shape (N,)
        """
        rows = [self.outputs(ti, xi, ui, p) for ti, xi, ui in zip(t, x, u_in)]
        return {name: np.array([r[name] for r in rows]) for name in self.output_names}

    def params_vector(self, values: Mapping[str, float]) -> np.ndarray:
        """Parameter vector from a name-to-value mapping; missing or extra names raise."""
        missing = set(self.param_names) - set(values)
        extra = set(values) - set(self.param_names)
        if missing or extra:
            raise ValueError(f"parameters: missing {sorted(missing)}, unknown {sorted(extra)}")
        return np.array([float(values[n]) for n in self.param_names])

    def _check(self, x, u_in, p):
        x = np.asarray(x, dtype=float)
        u_in = np.atleast_1d(np.asarray(u_in, dtype=float))
        p = np.atleast_1d(np.asarray(p, dtype=float))
        n_u = len(self.input_names)
        if x.shape != (len(self.state_names),):
            raise ValueError(f"state has shape {x.shape}, expected ({len(self.state_names)},)")
        if self.input_names and u_in.shape != (n_u,):
            raise ValueError(f"inputs have shape {u_in.shape}, expected ({n_u},)")
        if self.param_names and p.shape != (len(self.param_names),):
            raise ValueError(f"params have shape {p.shape}, expected ({len(self.param_names)},)")
        return x, u_in, p

    # --------------------------------------------------------- constructors
    @classmethod
    def from_function(cls, f: Callable, *, state_names: Sequence[str],
                      param_names: Sequence[str] = (), input_names: Sequence[str] = (),
                      n_q: int | None = None,
                      outputs: Mapping[str, Callable] | None = None,
                      mass_matrix: Callable | None = None) -> MechanicsModel:
        """Wrap a plain right-hand side ``f(t, x, u, p) -> dx/dt``.

        Parameters
        ----------
        f : callable
            ``f(t, x, u, p)`` returning an array of the state's shape.
        state_names : sequence of str
            Names of the state entries (fixes the state size).
        param_names, input_names : sequence of str
            Names of the entries of ``p`` and ``u``.
        n_q : int, optional
            Number of coordinates at the head of the state, if meaningful.
        outputs : mapping of str to callable, optional
            Observables ``g(t, x, u, p) -> float``.
        mass_matrix : callable, optional
            ``mass_matrix(t, x, u, p) -> M`` (n_speeds, n_speeds): the mass matrix of the
            equations ``M du/dt = f`` of the speeds ``x[n_q:]`` that ``f`` solves, if the
            model has one (a model written as ``M(q) q'' = f(q, q', u)``); it lets the
            equation-level check tell an inertia error from the other terms.
        """
        if mass_matrix is not None and n_q is None:
            raise ValueError("a mass matrix needs n_q (where the speeds start in the state)")
        outs = dict(outputs or {})

        def out_fn(t, x, u, p):
            return {k: float(g(t, x, u, p)) for k, g in outs.items()}

        return cls(tuple(state_names), n_q, tuple(param_names), tuple(input_names),
                   (), tuple(outs), f, None, out_fn if outs else None, mass_matrix)

    @classmethod
    def from_kane(cls, kane: me.KanesMethod, q: Sequence, u: Sequence,
                  params: Sequence[sp.Symbol], inputs: Sequence = (), *,
                  outputs: Mapping[str, sp.Expr] | None = None,
                  velocity_constraints: Sequence[sp.Expr] | None = None,
                  input_rates: str | None = None,
                  time_symbol: sp.Symbol | None = None) -> MechanicsModel:
        """Numeric model from a :class:`~sympy.physics.mechanics.KanesMethod`.

        Parameters
        ----------
        kane : KanesMethod
            With ``kanes_equations`` already called.
        q : sequence of dynamic symbols
            All coordinates of ``kane.q``, in the state order wanted.
        u : sequence of dynamic symbols
            The independent speeds, in the state order wanted; the other
            entries of ``kane.u`` are the dependent speeds.
        params : sequence of Symbol
            Every constant symbol of the equations, in the order of ``p``.
        inputs : sequence of dynamic symbols
            Specified functions of time, in the order of ``u_in``.
        outputs : mapping of str to expression, optional
            Observables in q, all speeds (dependent ones included), dq/dt,
            inputs, params and time.
        velocity_constraints : sequence of expression, optional
            The constraints ``= 0`` that determine the dependent speeds. By
            default those given to ``kane`` (read from its ``_k_nh``,
            ``_f_nh``: sympy keeps them private).
        input_rates : {None, "held", "supplied"}
            Treatment of time derivatives of inputs (module docstring).
        time_symbol : Symbol, optional
            The time of the dynamic symbols (default ``dynamicsymbols._t``).

        Returns
        -------
        MechanicsModel
        """
        from sympy.physics import mechanics as me

        from .mechanics_symbols import Symbols, kane_constraints, symbol_name
        time_symbol = me.dynamicsymbols._t if time_symbol is None else time_symbol
        kq, ku = list(kane.q), list(kane.u)
        q, u = list(q), list(u)
        if set(q) != set(kq) or len(q) != len(kq):
            raise ValueError(f"q must list the coordinates of kane.q = {kq}")
        if not set(u) <= set(ku) or len(set(u)) != len(u):
            raise ValueError(f"u must be distinct speeds of kane.u = {ku}")
        dep = [s for s in ku if s not in u]
        kdmap = kane.kindiffdict()
        cons = kane_constraints(kane, dep, velocity_constraints, kdmap)
        sym = Symbols(q, u + dep, [], inputs, params, time_symbol, input_rates)
        recipe = dict(mass="kane", names=[symbol_name(s) for s in q + u], n_q=len(q),
                      n_kq=len(kq), ind=[ku.index(s) for s in u], dcols=[ku.index(s) for s in dep],
                      order=[kq.index(s) for s in q] + [len(kq) + ku.index(s) for s in u],
                      dependent_names=[symbol_name(s) for s in dep])
        return _generated(recipe, sym, kane.mass_matrix_full, kane.forcing_full, cons, dep,
                          outputs, kdmap, params)

    @classmethod
    def from_lagrange(cls, lagrange: me.LagrangesMethod, q: Sequence,
                      params: Sequence[sp.Symbol], inputs: Sequence = (), *,
                      outputs: Mapping[str, sp.Expr] | None = None,
                      input_rates: str | None = None,
                      time_symbol: sp.Symbol | None = None) -> MechanicsModel:
        """Numeric model from a :class:`~sympy.physics.mechanics.LagrangesMethod`.

        Parameters
        ----------
        lagrange : LagrangesMethod
            With ``form_lagranges_equations`` already called.
        q : sequence of dynamic symbols
            All coordinates of ``lagrange.q``, in the state order wanted; the
            state is ``[q, dq/dt]``. With constraints, the state must satisfy
            them: the multipliers are solved and dropped.
        params, inputs, outputs, input_rates, time_symbol
            As in :meth:`from_kane` (outputs in q, dq/dt, inputs, params, t).

        Returns
        -------
        MechanicsModel
        """
        import sympy as sp
        from sympy.physics import mechanics as me

        from .mechanics_symbols import Symbols, symbol_name
        time_symbol = me.dynamicsymbols._t if time_symbol is None else time_symbol
        lq, q = list(lagrange.q), list(q)
        if set(q) != set(lq) or len(q) != len(lq):
            raise ValueError(f"q must list the coordinates of lagrange.q = {lq}")
        qd = [s.diff(time_symbol) for s in q]
        sym = Symbols(q, [], qd, inputs, params, time_symbol, input_rates)
        n = len(q)
        constrained = bool(getattr(lagrange, "coneqs", None))
        recipe = dict(mass=None if constrained else "lagrange",
                      names=[symbol_name(s) for s in q] + [f"d{symbol_name(s)}/dt" for s in q],
                      n_q=n, n_kq=n, perm=[lq.index(s) for s in q],
                      order=[lq.index(s) for s in q] + [n + lq.index(s) for s in q],
                      dependent_names=[])
        return _generated(recipe, sym, lagrange.mass_matrix_full, lagrange.forcing_full,
                          sp.zeros(0, 1), [], outputs, {}, params)

    @classmethod
    def cached(cls, build: Callable[[], MechanicsModel], *, sources: Sequence, name: str
               ) -> MechanicsModel:
        """The model ``build()`` derives (with :meth:`from_kane` or :meth:`from_lagrange`),
        kept on disk as generated code: a warm start neither derives nor imports sympy.

        Parameters
        ----------
        build : callable
            ``build() -> MechanicsModel``; runs only when the cache has no entry for the
            sources (the first start, or after any of them changed).
        sources : sequence of path
            Every file the derivation depends on (its bytes enter the key, with the text of
            this package's mechanics modules and the Python, sympy and numba versions).
        name : str
            An identifier naming the model in the cache folder.
        """
        from .mechanics_code import cached
        return cached(build, sources, name)




def _generated(recipe: dict, sym: Symbols, mass_full, forcing_full, cons, dep, outputs, kdmap,
               params) -> MechanicsModel:
    """Print the model's matrices as one generated module and assemble it
    (:mod:`.mechanics_code`): the same code a cached model runs."""
    import sympy as sp
    from sympy.physics import mechanics as me

    from .mechanics_code import assemble, source
    mass_full, forcing_full = sym.convert(mass_full), sym.convert(forcing_full)
    functions = {"mass_full": list(mass_full), "forcing_full": list(forcing_full)}
    explicit_t = False
    if dep:
        a_expr = cons.jacobian(dep)
        if set(dep) & me.find_dynamicsymbols(a_expr):
            raise ValueError("velocity constraints are not linear in the dependent speeds")
        a, b = sym.convert(a_expr), sym.convert(cons.xreplace(dict.fromkeys(dep, 0)))
        functions.update(cons_a=list(a), cons_b=list(b))
        explicit_t = sym.t in (a.free_symbols | b.free_symbols)
    names = list(outputs or {})
    if names:
        exprs = sp.Matrix([me.msubs(sp.sympify(outputs[k]), kdmap) for k in names])
        functions["outputs"] = list(sym.convert(exprs))
    n_inputs = len(sym.inputs) * (2 if sym.rates_mode == "supplied" else 1)
    recipe.update(n_full=mass_full.shape[0], n_input_args=n_inputs, n_dep=len(dep),
                  explicit_t=explicit_t, param_names=[str(p) for p in params],
                  input_names=list(sym.input_names), output_names=names)
    return assemble(source(recipe, functions, sym.arg_list))
