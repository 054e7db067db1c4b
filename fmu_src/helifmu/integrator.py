"""Dormand–Prince 5(4) with error control, in plain Python floats.

An embedded explicit Runge–Kutta pair (Dormand & Prince 1980; Hairer, Nørsett & Wanner,
*Solving ODEs I*, II.4–5) for an autonomous system ``y' = f(y, inputs)``: inside one
communication step the FMU's inputs are constant, so the right-hand side does not depend on
t. The step is generated for the system's equations (:func:`step_function`). The
proposed step size ``h`` is state: it is carried from one call to the next and saved and
restored with the FMU state. Work per call is bounded (``max_steps``, a step size floor),
so it terminates on every input.
"""
from __future__ import annotations

import math
import re

from .codegen import Equations, compile_namespace

# Why a step is discarded: printf formats shared with the C integrator (dopri5.h), so that
# both kinds of FMU say the same (helifmu.models.helicopter.model_h writes them into model.h).
#: The step size fell below its floor (the solution is too stiff or not finite).
MESSAGE_STEP_FLOOR = "the step size fell below its floor (the solution is too stiff or not finite)"
#: Too many steps: % max_steps.
MESSAGE_MAX_STEPS = "%d steps did not reach the end of the step"

# Butcher tableau of DOPRI5.
A21 = 1 / 5
A31, A32 = 3 / 40, 9 / 40
A41, A42, A43 = 44 / 45, -56 / 15, 32 / 9
A51, A52, A53, A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
A61, A62, A63, A64, A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
B1, B3, B4, B5, B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
# Error weights: 5th order minus embedded 4th order solution.
E1, E3, E4, E5, E6, E7 = (71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)

SAFETY, FAC_MIN, FAC_MAX = 0.9, 0.2, 5.0

_STAGES = (  # (stage letter, [(coefficient name, letter of the k it multiplies), ...])
    ("b", [("A21", "a")]),
    ("c", [("A31", "a"), ("A32", "b")]),
    ("d", [("A41", "a"), ("A42", "b"), ("A43", "c")]),
    ("e", [("A51", "a"), ("A52", "b"), ("A53", "c"), ("A54", "d")]),
    ("g", [("A61", "a"), ("A62", "b"), ("A63", "c"), ("A64", "d"), ("A65", "e")]),
)
_SOLUTION = [("B1", "a"), ("B3", "c"), ("B4", "d"), ("B5", "e"), ("B6", "g")]
_ERROR = [("E1", "a"), ("E3", "c"), ("E4", "d"), ("E5", "e"), ("E6", "g"), ("E7", "l")]


def _second_order_weights():
    """Weights for states whose derivative is another state (x' = v, x not read).

    Their stage derivatives are v's stage values, so with sum(B) = 1 and sum(E) = 0:
    z_x = y_x + h y_v + h^2 sum_m BETA_m k_vm and err_x = h^2 sum_m EPS_m k_vm.
    """
    A = {(j, m): globals()[c] for j, terms in _STAGES for c, m in terms}
    B = {m: globals()[c] for c, m in _SOLUTION}
    E = {m: globals()[c] for c, m in _ERROR}
    stages = "abcdeg"
    beta = {m: sum(B[j] * A.get((j, m), 0.0) for j in B) for m in stages}
    eps = {m: sum(E[j] * A.get((j, m), 0.0) for j in E if j != "l") + E["l"] * B.get(m, 0.0)
           for m in stages}
    # (exact zeros come out of the float tableau as about 1e-16)
    return ({m: w for m, w in beta.items() if abs(w) > 1e-12},
            {m: w for m, w in eps.items() if abs(w) > 1e-12})


def step_function(eq: Equations):
    """Generate one DOPRI5 step for the equations *eq*, right-hand side fused in.

    ``step(y, a, h, rtol, atol, f) -> (z, l, err)``: from y with ``a = rhs(y, f)``, the
    solution z after h, ``l = rhs(z, f)`` (first same as last) and the RMS error scaled by
    ``atol + rtol * max(|y|, |z|)``, infinite where z or l is not finite. Straight-line code: no loops, no calls but sin/cos,
    coefficients as literals, stage values only for the states the equations read, and
    states whose derivative is another state (q1' = u1 ...) advanced by the second-order
    weights of :func:`_second_order_weights` instead of their own stages. The generator's
    own names start with an underscore, so they never meet the equations' names.
    """
    n, states = len(eq.states), eq.states
    index = {f"d_{s}": i for i, s in enumerate(states)}
    # x' = v with v a state and x read by no equation: x needs no stages of its own.
    copies = {index[t]: states.index(e) for t, e in eq.code
              if t in index and e in states and t[2:] not in eq.read()}
    code = [(t, e) for t, e in eq.code if not (t in index and index[t] in copies)]
    read = {name for _, e in code for name in re.findall(r"\b\w+\b", e)}
    beta, eps = _second_order_weights()

    def combo(terms, i):  # h times the coefficient is a local computed once per step
        return " + ".join(f"_h{c} * _k{k}{i}" for c, k in terms)

    def weighted(weights, i, prefix):
        return " + ".join(f"_{prefix}{m} * _k{m}{i}" for m in weights)

    def stage(letter):  # the equations at the current state locals, d_<state> -> _k<letter><i>
        def rename(text):
            return re.sub(r"\bd_\w+\b", lambda m: f"_k{letter}{index[m.group(0)]}"
                          if m.group(0) in index else m.group(0), text)
        return [f"    {rename(t)} = {rename(e)}" for t, e in code]

    coefficients = sorted({c for _, terms in _STAGES for c, _ in terms}
                          | {c for c, _ in _SOLUTION} | {c for c, _ in _ERROR})
    # The tableau times h (and h^2 for the copy states): computed once per step size by
    # scaled(h) and cached by the integrator, since the step size repeats.
    scaled = [("_hh", "h")] + [(f"_h{c}", f"h * {globals()[c]!r}") for c in coefficients]
    if copies:
        scaled += [(f"_beta{m}", f"h * h * {w!r}") for m, w in beta.items()]
        scaled += [(f"_eps{m}", f"h * h * {w!r}") for m, w in eps.items()]
    names = ", ".join(name for name, _ in scaled)
    head = [f"    {', '.join(eq.inputs)}, = _f",
            f"    {', '.join(f'_y{i}' for i in range(n))}, = _y",
            f"    {', '.join(f'_ka{i}' for i in range(n))}, = _a"]
    src = []
    for letter, terms in _STAGES:
        src += [f"    {s} = _y{i} + {combo(terms, i)}" for i, s in enumerate(states) if s in read]
        src += stage(letter)
    for i in range(n):
        if i in copies:
            v = copies[i]
            src.append(f"    _z{i} = _y{i} + _hh * _y{v} + {weighted(beta, v, 'beta')}")
        else:
            src.append(f"    _z{i} = _y{i} + {combo(_SOLUTION, i)}")
    src += [f"    {s} = _z{i}" for i, s in enumerate(states) if s in read]
    src += stage("l")
    src += [f"    _kl{i} = _z{v}" for i, v in copies.items()]
    for i in range(n):
        error = weighted(eps, copies[i], "eps") if i in copies else combo(_ERROR, i)
        src += [f"    _p = _y{i} if _y{i} >= 0.0 else -_y{i}",
                f"    _q = _z{i} if _z{i} >= 0.0 else -_z{i}",
                f"    _w{i} = ({error}) / (atol + rtol * (_p if _p > _q else _q))"]
    src.append("    _err = sqrt((" + " + ".join(f"_w{i} * _w{i}" for i in range(n)) + f") / {n})")
    # A solution or derivative that is not finite is rejected (error inf), as the C
    # integrator does: x - x is 0 for every finite x and nan otherwise, and never overflows.
    src.append("    _fin = " + " + ".join(f"(_{a}{i} - _{a}{i})" for a in ("z", "kl") for i in range(n)))
    src.append("    _err = _err if _fin == 0.0 else 1e999")
    src.append(f"    return [{', '.join(f'_z{i}' for i in range(n))}], "
               f"[{', '.join(f'_kl{i}' for i in range(n))}], _err")
    # Two entries to the same body: step(.., h, ..) multiplies the tableau by h itself;
    # step.scaled_step(.., step.scaled(h), ..) takes the products computed once for a step
    # size that repeats (the integrator keeps them).
    args = "rtol, atol, _f, sin=sin, cos=cos, tan=tan, sqrt=sqrt"   # builtins as fast locals
    source = "\n".join([
        "def scaled(h):", f"    return ({', '.join(expr for _, expr in scaled)},)", "",
        f"def step(_y, _a, h, {args}):", *head, *[f"    {name} = {expr}" for name, expr in scaled],
        *src, "",
        f"def scaled_step(_y, _a, _hc, {args}):", *head, f"    {names}, = _hc", *src])
    namespace = compile_namespace(source)
    step = namespace["step"]
    step.scaled = namespace["scaled"]
    step.scaled_step = namespace["scaled_step"]
    return step


class IntegrationError(RuntimeError):
    """The integrator could not reach the end of the interval."""


class DormandPrince:
    """Adaptive Dormand–Prince 5(4) integrator.

    Parameters
    ----------
    rtol : float
        Relative tolerance; the absolute tolerance is ``atol = rtol`` (states of order 1
        in SI units) unless given.
    atol : float, optional
        Absolute tolerance.
    max_steps : int
        Most accepted plus rejected steps in one :meth:`integrate` call.

    Attributes
    ----------
    h : float or None
        Step size proposed for the next step; ``None`` until the first step is chosen.
    """

    def __init__(self, rtol: float, atol: float | None = None, max_steps: int = 100_000):
        if not (math.isfinite(rtol) and rtol > 0.0):
            raise ValueError(f"tolerance = {rtol!r}: must be a positive finite number")
        self.rtol = rtol
        self.atol = rtol if atol is None else atol
        self.max_steps = max_steps
        self.h: float | None = None
        self.k_last: list | None = None
        self._step = self._h_seen = self._h_scaled = self._scaled = None
        self.n_accepted = 0
        self.n_rejected = 0

    def _norm(self, v, y0, y1=None):
        rtol, atol = self.rtol, self.atol
        if y1 is None:
            w = [vi / (atol + rtol * abs(a)) for vi, a in zip(v, y0)]
        else:
            w = [vi / (atol + rtol * max(abs(a), abs(b))) for vi, a, b in zip(v, y0, y1)]
        return math.sqrt(sum(x * x for x in w) / len(w))  # inf, not OverflowError

    def _initial_step(self, rhs, f, y0, k1, span):
        """Starting step size (Hairer, Nørsett & Wanner, II.4)."""
        d0, d1 = self._norm(y0, y0), self._norm(k1, y0)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 or not math.isfinite(d1) else 0.01 * d0 / d1
        h0 = min(h0, span)
        try:
            k2 = rhs([y + h0 * k for y, k in zip(y0, k1)], f)
            d2 = self._norm([a - b for a, b in zip(k2, k1)], y0) / h0
        except (ArithmeticError, ValueError):
            return h0 * 1e-3
        if not math.isfinite(d2):
            return h0 * 1e-3
        dm = max(d1, d2)
        h1 = max(1e-6, h0 * 1e-3) if dm <= 1e-15 else (0.01 / dm) ** 0.2
        return min(100.0 * h0, h1, span)

    def integrate(self, rhs, step, f, y0: list, t0: float, t1: float, guard=None,
                  k1=None) -> list:
        """Integrate ``y' = rhs(y, f)`` from ``t0`` to ``t1`` and return ``y(t1)``.

        Parameters
        ----------
        rhs : callable
            ``rhs(y, f) -> list`` of derivatives.
        step : callable
            The step of :func:`step_function` for the same equations.
        f : list of float
            Inputs, constant over the interval.
        y0 : list of float
            State at ``t0``.
        t0, t1 : float
            Interval ends, ``t1 > t0``.
        guard : callable, optional
            ``guard(y_old, y_new)`` called after every accepted step; it may raise to stop.
        k1 : list of float, optional
            ``rhs(y0, f)`` if the caller has it (first same as last: :attr:`k_last` of the
            previous call when neither y nor f changed).

        Raises
        ------
        IntegrationError
            If the step size underflows or ``max_steps`` steps do not reach ``t1``.
        """
        span = t1 - t0
        t, y = t0, y0  # never changed in place
        if k1 is None:
            try:
                k1 = rhs(y, f)
            except (ArithmeticError, ValueError):  # as the C integrator: no step can be taken
                raise IntegrationError(MESSAGE_STEP_FLOOR) from None
        h = self.h if self.h is not None else self._initial_step(rhs, f, y, k1, span)
        fac_max = FAC_MAX
        rtol, atol, scaled_step = self.rtol, self.atol, step.scaled_step
        if self._step is not step:  # products of another step function are not ours
            self._step, self._h_seen, self._h_scaled, self._scaled = step, None, None, None
        for _ in range(self.max_steps):
            remaining = t1 - t
            last = h >= remaining * (1.0 - 1e-12)
            h_step = remaining if last else h
            try:
                if h_step == self._h_scaled:       # a step size that repeats: products kept
                    y_new, k7, err = scaled_step(y, k1, self._scaled, rtol, atol, f)
                elif h_step == self._h_seen:
                    self._h_scaled, self._scaled = h_step, step.scaled(h_step)
                    y_new, k7, err = scaled_step(y, k1, self._scaled, rtol, atol, f)
                else:
                    self._h_seen = h_step
                    y_new, k7, err = step(y, k1, h_step, rtol, atol, f)
            except (ArithmeticError, ValueError):
                err = math.inf
            if err <= 1.0:  # accept (a NaN error compares False and is rejected)
                self.n_accepted += 1
                if guard is not None:
                    guard(y, y_new)
                fac = SAFETY * err ** -0.2 if err > 0.0 else fac_max
                h_new = h_step * (fac_max if fac > fac_max else FAC_MIN if fac < FAC_MIN else fac)
                y, k1, fac_max = y_new, k7, FAC_MAX
                if last:
                    self.h = max(h_new, h) if h_step < h else h_new
                    self.k_last = k1
                    return y
                t += h_step
                h = h_new
            else:
                self.n_rejected += 1
                fac = FAC_MIN if not math.isfinite(err) else max(FAC_MIN, SAFETY * err ** -0.2)
                h = h_step * fac
                fac_max = 1.0
                h_min = 1e-14 * max(abs(t0), abs(t1), 1.0)
                if h < h_min:
                    raise IntegrationError(MESSAGE_STEP_FLOOR)
        raise IntegrationError(MESSAGE_MAX_STEPS % self.max_steps)
