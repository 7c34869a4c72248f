"""A state feedback refined over several plants at once: margins as constraints (issue 16).

The LQR gain of :mod:`slungload.analysis.state_feedback` is designed on one model (the
taut hover with first-order motors of the lead's time constant). On OS4 its margins are
measured, not designed: at the nominal plant the least damped pole has ``ζ = 0.32``, with
[S1]'s inflow the phase margin is 37°, with motors twice as slow 11°
(docs/state-feedback.md). This module refines that gain on the linearised OS4 loops of
several plants together, the margins and the damping being the objective and the
constraints:

    maximise t over K
    subject to  r_j(K) ≥ 1   for the "hard" cases' requirements j,
                r_j(K) ≥ t   for the "soft" cases' requirements j,
                K = K₀ ∘ (1 + θ),  θ within bounds,

where each requirement ``r_j`` is a measured quantity over its target: the phase margin of
each channel over 45°, its delay margin over 20 ms, the damping of the least damped pole
under 5 Hz over 0.4 (a soft minimum over the poles), the least damping of the poles above
5 Hz over 0.1, and (hard cases only) the wind-step figure of the start gain over the
refined one's (it may not get worse). ``θ`` scales the start gain's entries, so that the
refinement keeps its sparsity (an entry the LQR left at zero stays zero). Solved by
scipy's SLSQP with the requirements' exact gradients.

**The measurements and their gradients** (:class:`LoopCase`), for a sampled loop of
period ``dt`` with no sensor delay (OS4's default; a delayed loop is refused): ``Φ = A_d
+ B_d K_c`` (``A_d``, ``B_d``: the zero-order hold of the linearisation's ``A``, ``B``;
``K_c``: the gain on the chart, ``v = v* + K_c ξ``).

- A pole ``λ`` of ``Φ`` with right and left eigenvectors ``v``, ``w``: ``∂λ/∂K_c =
  (B_dᵀ w̄) vᵀ / (wᴴ v)``; ``s = ln λ / dt = σ + jω``, ``ζ = -σ/|s|``, ``dζ = ω (σ dω -
  ω dσ)/|s|³``.
- The loop broken at channel ``i`` (the others closed): ``L(z) = -k_i (zI - Φ_i)⁻¹ b_i``
  with ``Φ_i = A_d + B_d,others K_c,others``, ``k_i`` the gain's row ``i``. At a gain
  crossover ``ω_c`` (``|L| = 1``, found on a grid and refined by Newton's method),
  ``∂L/∂K_c = -h yᵀ`` with ``y = (z I - Φ_i)⁻¹ b_i``, ``h = (k_i (zI - Φ_i)⁻¹ B_d)`` and
  ``h_i = 1``; the crossover moves by ``dω_c = -Re(dL/L) / Re(L_ω/L)`` and the phase
  margin by ``dPM = Im(dL/L) + Im(L_ω/L) dω_c`` (``L_ω = dL/dω``); the delay margin is
  ``PM/ω_c``. The phase margin's definition is python-control's (tested against
  :func:`slungload.analysis.margins.analyse_gain`).
- The wind step (:func:`slungload.analysis.margins.wind_input`): the response of the
  load's horizontal position to a steady wind switched on at ``t = 0``, ``e_k = C x_k``,
  ``x_{k+1} = Φ x_k + b_w``. With the load's integral in the loop ``e`` returns to zero
  (``C x_ss = 0``, ``x_ss = (I - Φ)⁻¹ b_w``), and its energy is ``Σ e_k² = x_ssᵀ P
  x_ss`` with ``Φᵀ P Φ - P + CᵀC = 0``; the figure is ``sqrt(dt Σ e_k²)`` (m √s per m/s
  of wind). Its gradient: ``∂J/∂Φ = 2 P Φ S + 2 (I - Φ)⁻ᵀ P x_ss x_ssᵀ`` with ``Φ S Φᵀ -
  S + x_ss x_ssᵀ = 0``.

Every gradient is tested against central differences (tests/test_robust_feedback.py).
The refinement itself is a study (studies/taut_lqr.py ``robust``); what it gives is
reported with its flights and Monte Carlo in docs/state-feedback.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from slungload.analysis.margins import CHANNELS, Linearisation
from slungload.analysis.state_feedback import load_outputs

__all__ = [
    "TARGETS",
    "Crossover",
    "LoopCase",
    "Refinement",
    "refine_gain",
]

#: issue 16's targets: phase margin (deg), delay margin (s), damping of every pole under
#: ``DOMINANT_HZ``; and the least damping allowed above it
TARGETS: dict[str, float] = {"pm_deg": 45.0, "dm_s": 0.020, "zeta": 0.4, "zeta_fast": 0.1}
#: the poles whose damping counts as "dominant" (Hz), as in docs/margins.md
DOMINANT_HZ = 5.0


def _soft_min(values: np.ndarray, grads: np.ndarray, beta: float) -> tuple[float, np.ndarray]:
    """``-log(Σ exp(-β v))/β`` (≤ min v, within ``log(n)/β``) and its gradient."""
    m = float(values.min())
    e = np.exp(-beta * (values - m))
    w = e / e.sum()
    return m - math.log(e.sum()) / beta, np.tensordot(w, grads, axes=1)


@dataclass(frozen=True)
class Crossover:
    """One gain crossover of a broken loop: phase margin (deg), delay margin (s), the
    crossover (rad/s), and the margins' gradients with respect to the reduced gain."""

    pm_deg: float
    dm_s: float
    omega: float
    d_pm: np.ndarray
    d_dm: np.ndarray


class LoopCase:
    """One linearised loop, ready for :func:`refine_gain`: its zero-order hold, the gain's
    coordinates on its chart, a frequency grid, and optionally a wind input.

    Parameters
    ----------
    key : str
        A name for the case (reports).
    lin : Linearisation
        The linearised loop (no sensor delay: ``lin.delay == 0``).
    names : sequence of str
        The reduced gain's coordinates (``StateFeedback.names``); the chart's other
        coordinates (the plant's motor states) get no feedback.
    wind : numpy.ndarray, optional
        The wind input (:func:`slungload.analysis.margins.wind_input`), shape (n, 2):
        the chart's derivative per m/s of wind along x and y. Default: none (no wind
        figure).
    n_freq : int, optional
        Frequency grid points from 0.05 rad/s to the Nyquist frequency. Default: 700.
    flown : numpy.ndarray, optional
        The reduced gain ``lin`` was linearised flying: what the controller feeds back
        besides it (``lin.K`` less that gain on the chart: MA2's climb loss, MA6's force
        observer, their states) is then kept in the loop, fixed, whatever gain is
        analysed. Default: none (the gain alone).

    Raises
    ------
    ValueError
        If the loop has a sensor delay, or lacks a coordinate of ``names``.
    """

    def __init__(
        self,
        key: str,
        lin: Linearisation,
        names: Sequence[str],
        wind: np.ndarray | None = None,
        n_freq: int = 700,
        flown: np.ndarray | None = None,
    ) -> None:
        if lin.delay != 0:
            raise ValueError(f"lin: a loop without sensor delay is needed (got {lin.delay})")
        chart = list(lin.chart.names)
        missing = [n for n in names if n not in chart]
        if missing:
            raise ValueError(f"names: the chart lacks {', '.join(missing)}")
        self.key = key
        self.lin = lin
        self.dt = float(lin.dt)
        m, nv = lin.B.shape
        self.m, self.nv = m, nv
        inputs = lin.B if wind is None else np.hstack([lin.B, wind])
        Ad, Bd = _hold(lin.A, inputs, self.dt)
        self.Ad, self.Bd = Ad, Bd[:, :nv]
        self.Bw = None if wind is None else Bd[:, nv:]
        self.idx = np.array([chart.index(n) for n in names])
        self.w = np.geomspace(0.05, math.pi / self.dt * (1 - 1e-6), n_freq)
        self.z = np.exp(1j * self.w * self.dt)
        self.Cr = load_outputs(lin, chart)[0] if lin.chart.taut else None
        self.Kfix = np.zeros((nv, m))
        if flown is not None:
            self.Kfix = lin.K - self.chart_gain(np.asarray(flown, dtype=float))

    # the gain: reduced (``v = v* - K ξ_r``, state_feedback's convention) and on the chart
    def chart_gain(self, K: np.ndarray) -> np.ndarray:
        """The reduced gain ``K`` (nv, len(names)) as ``K_c`` on the chart (``v = v* + K_c ξ``).

        Parameters
        ----------
        K : numpy.ndarray
            The reduced gain.

        Returns
        -------
        numpy.ndarray
            ``K_c``, shape (nv, chart size).
        """
        Kc = self.Kfix.copy()
        Kc[:, self.idx] -= K
        return Kc

    def _reduced(self, G: np.ndarray) -> np.ndarray:
        """A gradient with respect to ``K_c`` as one with respect to the reduced ``K``."""
        return -G[:, self.idx]

    def closed_loop(self, K: np.ndarray) -> np.ndarray:
        """``Φ = A_d + B_d K_c``.

        Parameters
        ----------
        K : numpy.ndarray
            The reduced gain.

        Returns
        -------
        numpy.ndarray
            The sampled closed loop's transition matrix.
        """
        return self.Ad + self.Bd @ self.chart_gain(K)

    def poles(self, K: np.ndarray) -> list[tuple[float, float, np.ndarray]]:
        """Each closed-loop pole (one per conjugate pair): natural frequency (Hz), damping
        ratio and the damping ratio's gradient with respect to ``K`` (module doc).

        Parameters
        ----------
        K : numpy.ndarray
            The reduced gain.

        Returns
        -------
        list of (float, float, numpy.ndarray)
            ``(f_n, ζ, ∂ζ/∂K)`` per pole.
        """
        lam, VL, VR = scipy.linalg.eig(self.closed_loop(K), left=True, right=True)
        out = []
        for k, zk in enumerate(lam):
            if zk.imag < -1e-12 or abs(zk) < 1e-12:
                continue
            v, w = VR[:, k], VL[:, k]
            dlam = np.outer(w.conj() @ self.Bd, v) / (w.conj() @ v)
            s = np.log(complex(zk)) / self.dt
            ds = dlam / (zk * self.dt)
            sig, om, a = s.real, s.imag, abs(s)
            if a == 0.0:
                continue
            dzeta = om * (sig * ds.imag - om * ds.real) / a**3
            out.append((a / (2 * math.pi), -sig / a, self._reduced(dzeta)))
        return out

    def crossovers(self, K: np.ndarray, channel: int, newton: int = 3) -> list[Crossover]:
        """Every gain crossover of the loop broken at ``channel`` (module doc).

        Parameters
        ----------
        K : numpy.ndarray
            The reduced gain.
        channel : int
            The plant input (0 thrust, 1-3 the torques: ``margins.CHANNELS``).
        newton : int, optional
            Newton steps refining each crossover found on the grid. Default: 3.

        Returns
        -------
        list of Crossover
            Empty if ``|L|`` never crosses 1 on the grid.
        """
        Kc = self.chart_gain(K)
        others = [j for j in range(self.nv) if j != channel]
        Ai = self.Ad + self.Bd[:, others] @ Kc[others]
        b, k = self.Bd[:, channel], Kc[channel]
        eye = np.eye(self.m)
        M = self.z[:, None, None] * eye[None] - Ai[None]
        X = np.linalg.solve(M, np.broadcast_to(b[:, None], (len(self.z), self.m, 1)))[:, :, 0]
        lm = np.log(np.abs(X @ k))
        out = []
        for c in np.where(np.sign(lm[:-1]) != np.sign(lm[1:]))[0]:
            f = lm[c] / (lm[c] - lm[c + 1])
            w = self.w[c] * (self.w[c + 1] / self.w[c]) ** f
            for it in range(newton + 1):
                z = np.exp(1j * w * self.dt)
                R = np.linalg.inv(z * eye - Ai)
                y, u = R @ b, k @ R
                L = -(k @ y)
                Lw = (u @ y) * 1j * self.dt * z  # dL/dω = dL/dz · j dt z, dL/dz = k R² b
                if it < newton:
                    w -= math.log(abs(L)) / (Lw / L).real
            h = u @ self.Bd
            h[channel] = 1.0
            q = -np.outer(h, y) / L  # (∂L/∂K_c)/L
            dw = -q.real / (Lw / L).real
            pm = ((math.degrees(np.angle(L)) + 360.0) % 360.0) - 180.0
            dpm = np.degrees(q.imag + (Lw / L).imag * dw)
            pmr = math.radians(pm % 360.0)
            ddm = np.radians(dpm) / w - pmr * dw / w**2
            out.append(Crossover(pm, pmr / w, w, self._reduced(dpm), self._reduced(ddm)))
        return out

    def wind_step(self, K: np.ndarray, axis: int) -> tuple[float, np.ndarray]:
        """The wind-step figure ``sqrt(dt Σ e_k²)`` of the load's position along ``axis``
        (m √s per m/s of wind) and its gradient with respect to ``K`` (module doc).

        Parameters
        ----------
        K : numpy.ndarray
            The reduced gain.
        axis : int
            0 for x, 1 for y (the wind and the load's position along it).

        Returns
        -------
        figure : float
            ``sqrt(dt x_ssᵀ P x_ss)``; ``inf`` (with a zero gradient) if ``K`` leaves the
            sampled loop unstable, where the sum diverges (a search may step there: its
            damping requirements then pull it back).
        gradient : numpy.ndarray
            Its gradient with respect to ``K``.

        Raises
        ------
        ValueError
            If the case has no wind input or no load (a slack linearisation).
        """
        if self.Bw is None or self.Cr is None:
            raise ValueError("wind_step: the case needs a wind input and a taut linearisation")
        Phi = self.closed_loop(K)
        if np.abs(np.linalg.eigvals(Phi)).max() >= 1.0:
            return math.inf, np.zeros_like(K, dtype=float)
        IA = np.eye(self.m) - Phi
        xss = np.linalg.solve(IA, self.Bw[:, axis])
        C = self.Cr[axis]
        P = scipy.linalg.solve_discrete_lyapunov(Phi.T, np.outer(C, C))
        S = scipy.linalg.solve_discrete_lyapunov(Phi, np.outer(xss, xss))
        J = float(xss @ P @ xss)
        G = 2.0 * P @ Phi @ S + 2.0 * np.outer(np.linalg.solve(IA.T, P @ xss), xss)
        r = math.sqrt(J * self.dt)
        return r, self._reduced(self.Bd.T @ G) * self.dt / (2.0 * r)

    def requirements(
        self,
        K: np.ndarray,
        wind_base: Sequence[float] | None = None,
        beta: float = 60.0,
        targets: dict[str, float] | None = None,
    ) -> tuple[list[str], np.ndarray, np.ndarray]:
        """The case's requirements ``r_j`` (module doc) and their gradients.

        Parameters
        ----------
        K : numpy.ndarray
            The reduced gain.
        wind_base : sequence of float, optional
            The wind-step figures (x, y) not to exceed; none: no wind requirement.
        beta : float, optional
            The soft minimum's sharpness over the poles' damping. Default: 60.
        targets : dict, optional
            ``pm_deg``, ``dm_s``, ``zeta``, ``zeta_fast`` (a requirement is its measured
            value over its target). Default: :data:`TARGETS`, issue 16's.

        Returns
        -------
        labels : list of str
            ``"<key> pm <channel>"``, ``"... dm ..."``, ``"... zeta"``, ``"... zeta fast"``,
            ``"... wind x|y"``.
        values : numpy.ndarray
            Each ``r_j`` (1 at its target).
        gradients : numpy.ndarray
            ``∂r_j/∂K``, shape (len(values), *K.shape).
        """
        tg = TARGETS if targets is None else targets
        labels: list[str] = []
        vals: list[float] = []
        grads: list[np.ndarray] = []
        for i, name in enumerate(CHANNELS):
            cr = self.crossovers(K, i)
            if not cr:
                continue
            a = min(cr, key=lambda c: c.pm_deg)
            d = min(cr, key=lambda c: c.dm_s)
            labels += [f"{self.key} pm {name}", f"{self.key} dm {name}"]
            vals += [a.pm_deg / tg["pm_deg"], d.dm_s / tg["dm_s"]]
            grads += [a.d_pm / tg["pm_deg"], d.d_dm / tg["dm_s"]]
        poles = self.poles(K)
        for tag, sel, target in (
            ("zeta", [p for p in poles if p[0] < DOMINANT_HZ], tg["zeta"]),
            ("zeta fast", [p for p in poles if p[0] >= DOMINANT_HZ], tg["zeta_fast"]),
        ):
            if sel:
                z, g = _soft_min(np.array([p[1] for p in sel]), np.array([p[2] for p in sel]), beta)
                labels.append(f"{self.key} {tag}")
                vals.append(z / target)
                grads.append(g / target)
        if wind_base is not None:
            for axis, base in enumerate(wind_base):
                r, g = self.wind_step(K, axis)
                labels.append(f"{self.key} wind {'xy'[axis]}")
                vals.append(base / r)
                grads.append(-base / r**2 * g)
        return labels, np.array(vals), np.array(grads)


def _hold(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order hold of ``ẋ = A x + B u`` at ``dt`` (the block exponential)."""
    m, nu = B.shape
    M = np.zeros((m + nu, m + nu))
    M[:m, :m] = A * dt
    M[:m, m:] = B * dt
    E = scipy.linalg.expm(M)
    return E[:m, :m], E[:m, m:]


@dataclass
class Refinement:
    """The result of :func:`refine_gain`."""

    K: np.ndarray
    theta: np.ndarray
    t: float
    iterations: int
    message: str
    requirements: dict[str, float] = field(default_factory=dict)
    #: the iteration whose point is kept (0: the start): the best seen, one that meets
    #: every hard requirement first, then the least requirement (the hard ones up to 1)
    kept: int = 0
    #: every requirement's value at ``K0``
    start: dict[str, float] = field(default_factory=dict)


def refine_gain(
    K0: np.ndarray,
    hard: Sequence[LoopCase],
    soft: Sequence[LoopCase],
    bounds: Callable[[int, int], tuple[float, float]],
    max_iter: int = 60,
    cap: float = 1.6,
    callback: Callable[[int, float, str], Any] | None = None,
    targets: dict[str, float] | None = None,
) -> Refinement:
    """Refine ``K0`` over the ``hard`` and ``soft`` cases (module doc) by SLSQP.

    Parameters
    ----------
    K0 : numpy.ndarray
        The start gain (reduced, e.g. LQR's ``StateFeedback.K``).
    hard : sequence of LoopCase
        Cases whose every requirement must reach 1; with a wind input, their wind-step
        figures may not exceed ``K0``'s.
    soft : sequence of LoopCase
        Cases whose least requirement is maximised.
    bounds : callable
        ``bounds(row, column) -> (low, high)``: the range of ``θ`` for entry ``K[row,
        column]`` (``K = K0 (1 + θ)``).
    max_iter : int, optional
        SLSQP's iteration limit. Default: 60.
    cap : float, optional
        Requirements above ``cap`` count as ``cap`` (met with room; they do not steer
        the search). Default: 1.6.
    callback : callable, optional
        Called each iteration with ``(iteration, t, least requirement's label)``.
    targets : dict, optional
        The requirements' targets (:meth:`LoopCase.requirements`). Default:
        :data:`TARGETS`.

    Returns
    -------
    Refinement
        The best point SLSQP visited (one meeting every hard requirement first, then the
        least requirement of all, the hard ones counted up to 1; the start counts): its
        gain, ``θ``, the
        soft cases' least requirement ``t``, every requirement's value there and at
        ``K0``, and the iteration it came from; SLSQP's iteration count and message.
    """
    from scipy.optimize import minimize

    K0 = np.asarray(K0, dtype=float)
    base = {c.key: [c.wind_step(K0, a)[0] for a in (0, 1)] for c in hard if c.Bw is not None}
    cases = [(c, True) for c in hard] + [(c, False) for c in soft]
    n = K0.size
    memo: dict[bytes, Any] = {}

    def evaluate(x: np.ndarray) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
        key = x.tobytes()
        if key not in memo:
            memo.clear()
            K = K0 * (1.0 + x[:-1].reshape(K0.shape))
            labels, vals, grads, is_hard = [], [], [], []
            for c, h in cases:
                lab, v, g = c.requirements(K, base.get(c.key) if h else None, targets=targets)
                labels += lab
                vals.append(v)
                grads.append(g.reshape(len(v), -1) * K0.ravel())  # ∂/∂θ
                is_hard += [h] * len(v)
            memo[key] = (labels, np.concatenate(vals), np.vstack(grads), np.array(is_hard))
        return memo[key]

    def con(x: np.ndarray) -> np.ndarray:
        _, v, _, h = evaluate(x)
        return np.minimum(v, cap) - np.where(h, 1.0, x[-1])

    def con_jac(x: np.ndarray) -> np.ndarray:
        _, v, g, h = evaluate(x)
        return np.hstack([g * (v < cap)[:, None], -(~h)[:, None].astype(float)])

    x0 = np.zeros(n + 1)
    labels0, v0, _, h0 = evaluate(x0)
    x0[-1] = float(v0[~h0].min()) if (~h0).any() else 0.0
    rows, cols = K0.shape
    bnds = [bounds(k // cols, k % cols) for k in range(n)] + [(None, None)]
    count = [0]

    def score(x: np.ndarray) -> tuple[bool, float]:
        """``(feasible, least)``: whether every hard requirement is met, then the least
        requirement of all, the hard ones counted up to 1 (their target; above it they
        are met) and the soft ones as they are."""
        _, v, _, h = evaluate(x)
        hard_min = float(v[h].min()) if h.any() else 1.0
        soft_min = float(v[~h].min()) if (~h).any() else 1.0
        return hard_min >= 1.0 - 1e-9, min(min(hard_min, 1.0), soft_min)

    # the best point seen, not SLSQP's last: from an infeasible start it may step into a
    # gain that destabilises the loop and stop there ("positive directional derivative")
    best = [x0.copy(), score(x0), 0]

    def keep(x: np.ndarray, it: int) -> None:
        sc = score(x)
        if np.isfinite(sc[1]) and sc > best[1]:
            best[0], best[1], best[2] = x.copy(), sc, it

    def step(x: np.ndarray) -> None:
        count[0] += 1
        keep(x, count[0])
        if callback is not None:
            labels, v, _, h = evaluate(x)
            j = int(np.argmin(np.where(h, np.inf, v))) if (~h).any() else int(np.argmin(v))
            callback(count[0], float(x[-1]), labels[j])

    res = minimize(
        lambda x: -x[-1],
        x0,
        jac=lambda x: np.r_[np.zeros(n), -1.0],
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": con, "jac": con_jac}],
        bounds=bnds,
        callback=step,
        options={"maxiter": max_iter, "ftol": 1e-6},
    )
    keep(res.x, count[0])
    x = best[0]
    labels, v, _, h = evaluate(x)
    theta = x[:-1].reshape(K0.shape)
    return Refinement(
        K=K0 * (1.0 + theta),
        theta=theta,
        t=float(v[~h].min()) if (~h).any() else math.nan,
        iterations=int(res.nit),
        message=str(res.message),
        requirements=dict(zip(labels, map(float, v), strict=True)),
        kept=best[2],
        start=dict(zip(labels0, map(float, v0), strict=True)),
    )
