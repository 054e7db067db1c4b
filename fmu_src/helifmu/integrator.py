"""Dormand–Prince 5(4) with error control, in plain Python floats.

An embedded explicit Runge–Kutta pair (Dormand & Prince 1980; Hairer, Nørsett & Wanner,
*Solving ODEs I*, II.4–5) for an autonomous system ``y' = f(y)``: inside one communication
step the FMU's inputs are constant, so the right-hand side does not depend on t. The
proposed step size ``h`` is state: it is carried from one call to the next and saved and
restored with the FMU state. Work per call is bounded (``max_steps``, a step size floor),
so it terminates on every input.
"""
from __future__ import annotations

import math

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


def make_stepper(n: int):
    """Generate ``step(f, y, a, h, rtol, atol) -> (y_new, l, err)``: one DOPRI5 step for n
    states, unrolled into straight-line float arithmetic (no per-element loops), where a and
    l are the first and last (FSAL) stage derivatives and err the RMS scaled error."""
    idx = range(n)
    ys = ", ".join(f"y{i}" for i in idx)
    src = ["def step(f, y, a, h, rtol, atol):", f"    {ys}, = y", "    " + ", ".join(f"a{i}" for i in idx) + ", = a"]

    def combo(terms, i):  # coefficients as float literals: constants, not global look-ups
        return " + ".join(f"{globals()[c]!r} * {k}{i}" for c, k in terms)

    for letter, terms in _STAGES:
        args = ", ".join(f"y{i} + h * ({combo(terms, i)})" for i in idx)
        src.append(f"    {', '.join(f'{letter}{i}' for i in idx)}, = f([{args}])")
    src.append("    z = [" + ", ".join(f"y{i} + h * ({combo(_SOLUTION, i)})" for i in idx) + "]")
    src.append("    l = f(z)")
    src.append(f"    {', '.join(f'z{i}' for i in idx)}, = z")
    src.append(f"    {', '.join(f'l{i}' for i in idx)}, = l")
    for i in idx:  # scale atol + rtol * max(|y|, |z|), without function calls
        src.append(f"    p = y{i} if y{i} >= 0.0 else -y{i}")
        src.append(f"    q = z{i} if z{i} >= 0.0 else -z{i}")
        src.append(f"    w{i} = h * ({combo(_ERROR, i)}) / (atol + rtol * (p if p > q else q))")
    src.append("    err = sqrt((" + " + ".join(f"w{i} * w{i}" for i in idx) + f") / {n})")
    src.append("    return z, l, err")
    namespace = {"sqrt": math.sqrt}
    exec("\n".join(src), namespace)  # generated from the tableau above, no outside input
    return namespace["step"]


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
        self.n_accepted = 0
        self.n_rejected = 0

    _steppers: dict = {}

    @classmethod
    def _stepper(cls, n):
        if n not in cls._steppers:
            cls._steppers[n] = make_stepper(n)
        return cls._steppers[n]

    def _norm(self, v, y0, y1=None):
        rtol, atol = self.rtol, self.atol
        if y1 is None:
            w = [vi / (atol + rtol * abs(a)) for vi, a in zip(v, y0)]
        else:
            w = [vi / (atol + rtol * max(abs(a), abs(b))) for vi, a, b in zip(v, y0, y1)]
        return math.sqrt(sum(x * x for x in w) / len(w))  # inf, not OverflowError

    def _initial_step(self, f, y0, k1, span):
        """Starting step size (Hairer, Nørsett & Wanner, II.4)."""
        d0, d1 = self._norm(y0, y0), self._norm(k1, y0)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 or not math.isfinite(d1) else 0.01 * d0 / d1
        h0 = min(h0, span)
        try:
            k2 = f([y + h0 * k for y, k in zip(y0, k1)])
            d2 = self._norm([a - b for a, b in zip(k2, k1)], y0) / h0
        except (ArithmeticError, ValueError):
            return h0 * 1e-3
        if not math.isfinite(d2):
            return h0 * 1e-3
        dm = max(d1, d2)
        h1 = max(1e-6, h0 * 1e-3) if dm <= 1e-15 else (0.01 / dm) ** 0.2
        return min(100.0 * h0, h1, span)

    def integrate(self, f, y0: list, t0: float, t1: float, guard=None, k1=None) -> list:
        """Integrate ``y' = f(y)`` from ``t0`` to ``t1`` and return ``y(t1)``.

        Parameters
        ----------
        f : callable
            ``f(y) -> list`` of derivatives.
        y0 : list of float
            State at ``t0``.
        t0, t1 : float
            Interval ends, ``t1 > t0``.
        guard : callable, optional
            ``guard(y_old, y_new)`` called after every accepted step; it may raise to stop.
        k1 : list of float, optional
            ``f(y0)`` if the caller has it (first same as last: :attr:`k_last` of the
            previous call when neither y nor f changed).

        Raises
        ------
        IntegrationError
            If the step size underflows or ``max_steps`` steps do not reach ``t1``.
        """
        span = t1 - t0
        t, y = t0, list(y0)
        if k1 is None:
            try:
                k1 = f(y)
            except (ArithmeticError, ValueError) as e:
                raise IntegrationError(f"right-hand side failed at t = {t0!r}: {e}") from None
        h = self.h if self.h is not None else self._initial_step(f, y, k1, span)
        fac_max = FAC_MAX
        h_min = 1e-14 * max(abs(t0), abs(t1), 1.0)
        step, rtol, atol = self._stepper(len(y)), self.rtol, self.atol
        for _ in range(self.max_steps):
            remaining = t1 - t
            last = h >= remaining * (1.0 - 1e-12)
            h_step = remaining if last else h
            try:
                y_new, k7, err = step(f, y, k1, h_step, rtol, atol)
            except (ArithmeticError, ValueError):
                err = math.inf
            if err <= 1.0:  # accept (a NaN error compares False and is rejected)
                self.n_accepted += 1
                if guard is not None:
                    guard(y, y_new)
                fac = fac_max if err == 0.0 else min(fac_max, max(FAC_MIN, SAFETY * err ** -0.2))
                h_new = h_step * fac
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
                if h < h_min:
                    raise IntegrationError(
                        f"step size {h:.3g} s fell below {h_min:.3g} s at t = {t!r} "
                        "(the solution is too stiff or not finite)")
        raise IntegrationError(f"{self.max_steps} steps did not reach t = {t1!r} from t = {t0!r}")
