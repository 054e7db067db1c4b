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
        self.n_accepted = 0
        self.n_rejected = 0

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

    def integrate(self, f, y0: list, t0: float, t1: float, guard=None) -> list:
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

        Raises
        ------
        IntegrationError
            If the step size underflows or ``max_steps`` steps do not reach ``t1``.
        """
        span = t1 - t0
        t, y = t0, list(y0)
        try:
            k1 = f(y)
        except (ArithmeticError, ValueError) as e:
            raise IntegrationError(f"right-hand side failed at t = {t0!r}: {e}") from None
        h = self.h if self.h is not None else self._initial_step(f, y, k1, span)
        fac_max = FAC_MAX
        h_min = 1e-14 * max(abs(t0), abs(t1), 1.0)
        for _ in range(self.max_steps):
            remaining = t1 - t
            last = h >= remaining * (1.0 - 1e-12)
            h_step = remaining if last else h
            try:
                k2 = f([a + h_step * (A21 * b) for a, b in zip(y, k1)])
                k3 = f([a + h_step * (A31 * b + A32 * c) for a, b, c in zip(y, k1, k2)])
                k4 = f([a + h_step * (A41 * b + A42 * c + A43 * d)
                        for a, b, c, d in zip(y, k1, k2, k3)])
                k5 = f([a + h_step * (A51 * b + A52 * c + A53 * d + A54 * e)
                        for a, b, c, d, e in zip(y, k1, k2, k3, k4)])
                k6 = f([a + h_step * (A61 * b + A62 * c + A63 * d + A64 * e + A65 * g)
                        for a, b, c, d, e, g in zip(y, k1, k2, k3, k4, k5)])
                y_new = [a + h_step * (B1 * b + B3 * d + B4 * e + B5 * g + B6 * k)
                         for a, b, d, e, g, k in zip(y, k1, k3, k4, k5, k6)]
                k7 = f(y_new)
                err = self._norm([h_step * (E1 * b + E3 * d + E4 * e + E5 * g + E6 * k + E7 * l)
                                  for b, d, e, g, k, l in zip(k1, k3, k4, k5, k6, k7)], y, y_new)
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
