r"""``inertial-coupling-qp`` on a whole robot: the spatial inertial-coupling tasks ranked as a QP with limits and cones.

Variables :math:`x = (\dot v, \lambda)` (accelerations, the mode's constraint forces). The physics are
equalities: the constraints :math:`J_c\dot v = -\gamma` and the passive rows (stage and base)
:math:`M_p\dot v + b_p - f_p = J_{c,p}^T\lambda`; the torque is affine in ``x``,
:math:`\tau = M_j\dot v + b_j - f_j - J_{c,j}^T\lambda`. The inequalities, each a **family** named in
errors:

- ``torque limits``: :math:`|\tau_i| \le s\,\bar\tau_i` (the URDF's effort limits times
  ``torque_limit_scale``);
- ``joint ranges``: :math:`q + \Delta t\,\dot q + \tfrac12\Delta t^2\ddot q` within the URDF's limits;
- ``contact wrench cones``: per foot in contact, in its sole (or toe) frame, :math:`f_z \ge 0`,
  :math:`|f_x|, |f_y| \le \mu f_z / \sqrt 2` (the pyramid inside the cone of the support's ``mu``), and the
  CoP inside the sole rectangle (on a toe line: along it).

The tasks, ranked (CoM > board tilt > torso > posture, then the least-norm constraint force): the CoM's
``x, y`` acceleration, the tilt acceleration, the base's angular acceleration and the joint accelerations,
with the references of :class:`~uneven.controllers.spatial_inertial_coupling.SpatialTasks`. Level ``k``
minimises its squared residual over the optimum set of the levels above it: after each level the
variables are :math:`x = x_k + Z_k\xi` with :math:`Z_k` a basis of the null space of the task matrices so
far (the earlier optima as equalities), and each level is one ProxQP problem in :math:`\xi`. When the
unconstrained ranked solution satisfies every inequality it is the answer (no QP is solved): it is
``inertial-coupling``'s closed form. The levels go to ProxQP (the plain build) through ProxSuite's own
interface, with tight infeasibility thresholds (:func:`solve_level`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uneven.controllers import qp
from uneven.controllers.base import ControlOutput, SpatialControllerType
from uneven.controllers.spatial_inertial_coupling import HEIGHT_WEIGHT, SpatialTasks, gains_of, record, resolve
from uneven.controllers.spatial_inertial_coupling import KEYS as IC_KEYS
from uneven.controllers.spatial_tasks import NULL_TOL, SpatialContext, com_terms, null_basis, reduce
from uneven.core.errors import QPError
from uneven.core.fields import POSITIVE, Field
from uneven.model.spatial.constraints import TOE_ROWS, SoleOnSupport
from uneven.model.spatial.robot import GRAVITY

#: an inequality holds when its residual is at most this [N, N m, rad]
FEASIBILITY_TOL = 1e-9
#: the proximal term of every level on the directions its task leaves free [-]
REGULARIZATION = 1e-4


#: the QP levels keep every (unit-norm) inequality row this far inside its bound [units of the row]
INNER = 1e-6
#: ProxQP's absolute tolerances for the levels, tried in turn while it reports MAX_ITER_REACHED [units of the
#: whitened problem]
LEVEL_EPS = (1e-9, 1e-7)
#: ProxQP's infeasibility thresholds: far below its default (1e-4), which calls some feasible levels (Talos on a
#: ball board) primal infeasible
INFEASIBILITY_EPS = 1e-14


def solve_level(P: np.ndarray, q: np.ndarray, G: np.ndarray, h: np.ndarray, t: float, what: str) -> np.ndarray:
    """``min 1/2 y^T P y + q^T y`` s.t. ``G y <= h`` by ProxQP (its plain build), or :class:`QPError`.

    ProxSuite's own interface rather than qpsolvers', which does not pass the infeasibility thresholds.
    """
    qp._qpsolvers()  # loads ProxSuite's plain build
    import proxsuite

    n, m = P.shape[0], G.shape[0]
    if not all(np.all(np.isfinite(a)) for a in (P, q, G, h)):
        raise QPError(t, "QP", what, "the problem has non-finite entries (state or model diverged)")
    for eps in LEVEL_EPS:
        solver = proxsuite.proxqp.dense.QP(n, 0, m)
        st = solver.settings
        st.eps_abs, st.eps_rel, st.max_iter = eps, 0.0, qp.MAX_ITER
        st.eps_primal_inf, st.eps_dual_inf = INFEASIBILITY_EPS, INFEASIBILITY_EPS
        solver.init(P, q, None, None, G if m else None, np.full(m, -1e20) if m else None, h if m else None)
        solver.solve()
        status = str(solver.results.info.status).split(".")[-1]
        if "MAX_ITER" not in status:
            break
    y = np.asarray(solver.results.x, dtype=float)
    if status != "PROXQP_SOLVED" or not np.all(np.isfinite(y)):
        raise QPError(t, "QP", what, f"ProxQP found no solution (status {status})")
    return y


class Inequalities:
    """``C x <= d`` by family."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, np.ndarray, np.ndarray]] = []

    def add(self, family: str, C: np.ndarray, d: np.ndarray) -> None:
        """Append rows of a family."""
        if C.shape[0]:
            self.rows.append((family, C, d))

    def stacked(self, families: set[str] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """All rows (or those of ``families``)."""
        parts = [(C, d) for f, C, d in self.rows if families is None or f in families]
        if not parts:
            return np.zeros((0, 0)), np.zeros(0)
        return np.vstack([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def cone_rows(scene: Any, mode: Any, mu: float, nv: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """The contact wrench cone rows on ``x = (vdot, lambda)`` (module docstring)."""
    cs = mode.constraints
    slices = cs.slices()
    keep = list(cs.keep) if cs.keep is not None else list(range(cs.size))
    where = {full: i for i, full in enumerate(keep)}
    mu_p = mu / np.sqrt(2.0)
    out = []
    for c in cs.constraints:
        if not isinstance(c, SoleOnSupport):
            continue
        sole = scene.robot.feet[0 if c.name == "left" else 1]
        x0, x1, y0, y1 = sole.rectangle
        toe = tuple(c.selection) == TOE_ROWS
        start = slices[c.name].start
        col = {}
        for r, comp in enumerate(c.selection):
            col[comp] = where.get(start + r)

        def vec(coeffs: dict[int, float], col: dict = col) -> np.ndarray:
            row = np.zeros(nv + m)
            for comp, a in coeffs.items():
                if col.get(comp) is not None:
                    row[nv + col[comp]] += a
            return row

        FX, FY, FZ, MX, MY = 0, 1, 2, 3, 4
        rows = [
            vec({FZ: -1.0}),
            vec({FX: 1.0, FZ: -mu_p}),
            vec({FX: -1.0, FZ: -mu_p}),
            vec({FY: 1.0, FZ: -mu_p}),
            vec({FY: -1.0, FZ: -mu_p}),
        ]
        if toe:
            cy = sole.centre[1]
            rows += [vec({MX: 1.0, FZ: -(y1 - cy)}), vec({MX: -1.0, FZ: y0 - cy})]
        else:
            rows += [
                vec({MY: -1.0, FZ: -x1}),
                vec({MY: 1.0, FZ: x0}),
                vec({MX: 1.0, FZ: -y1}),
                vec({MX: -1.0, FZ: y0}),
            ]
        out += rows
    if not out:
        return np.zeros((0, nv + m)), np.zeros(0)
    return np.array(out), np.zeros(len(out))


def _norm(G: np.ndarray) -> float:
    """The largest singular value of ``G`` (0 for an empty one)."""
    return float(np.linalg.norm(G, 2)) if G.size else 0.0


class SpatialInertialCouplingQP:
    """The ranked QP (module docstring)."""

    name = "inertial-coupling-qp"

    def __init__(
        self, gains: Any, setup: Any, period: float, torque_scale: float, ranges: bool, always_qp: bool = False
    ) -> None:
        self.tasks = SpatialTasks(gains, setup, period)
        self.period = period
        m = setup.model
        self.act = list(m.actuated)
        eff = np.asarray(m.model.effortLimit, dtype=float)[self.act]
        self.tau_max = np.where(eff > 0.0, eff * torque_scale, np.inf)
        iq = list(range(m.nq - m.n_joints, m.nq))
        self.q_lo = np.asarray(m.model.lowerPositionLimit, dtype=float)[iq] if ranges else None
        self.q_hi = np.asarray(m.model.upperPositionLimit, dtype=float)[iq] if ranges else None
        self.mu = float(getattr(setup.support, "mu", 1.0))
        self.weight = float(m.robot_mass) * GRAVITY
        self.always_qp = always_qp
        self.last: dict[str, Any] = {}

    def _problem(self, inp: Any) -> tuple:
        tk, m = self.tasks, self.tasks.model
        red = reduce(m, tk.setup.support, tk.axis, inp.q, inp.v, inp.mode, inp.t)
        _c, _vc, Jg, dg = com_terms(m, inp.q, inp.v)
        _levels, _aff, tilt_ref, refs = tk.levels(inp, red)
        red = refs["reduction"]  # the stage's spring and damper at the period's middle
        nv, nc = m.nv, red.Jc.shape[0]
        p, j = list(m.passive), self.act
        # physics equalities
        E = np.zeros((nc + len(p), nv + nc))
        e = np.zeros(nc + len(p))
        E[:nc, :nv] = red.Jc
        e[:nc] = -red.gamma
        E[nc:, :nv] = red.M[p]
        E[nc:, nv:] = -red.Jc[:, p].T
        e[nc:] = -(red.b[p] - red.f[p])
        # torque map
        T = np.zeros((len(j), nv + nc))
        T[:, :nv] = red.M[j]
        T[:, nv:] = -red.Jc[:, j].T
        t0 = red.b[j] - red.f[j]
        ineq = Inequalities()
        fin = np.isfinite(self.tau_max)
        ineq.add(
            "torque limits",
            np.vstack([T[fin], -T[fin]]),
            np.concatenate([self.tau_max[fin] - t0[fin], self.tau_max[fin] + t0[fin]]),
        )
        if self.q_lo is not None:
            dt = self.period
            qj, vj = inp.q[m.nq - m.n_joints :], inp.v[j]
            A = np.zeros((len(j), nv + nc))
            A[:, j] = 0.5 * dt * dt * np.eye(len(j))
            pred = qj + dt * vj
            lo, hi = np.isfinite(self.q_lo), np.isfinite(self.q_hi)
            ineq.add(
                "joint ranges",
                np.vstack([A[hi], -A[lo]]),
                np.concatenate([(self.q_hi - pred)[hi], (pred - self.q_lo)[lo]]),
            )
        Cc, dc = cone_rows(m.scene, inp.mode, self.mu, nv, nc)
        ineq.add("contact wrench cones", Cc, dc)
        # tasks

        def task(J: np.ndarray) -> np.ndarray:
            G = np.zeros((J.shape[0], nv + nc))
            G[:, :nv] = J
            return G

        levels = [("com", task(Jg[:2]), refs["com"] - dg[:2])]
        if tilt_ref is not None:
            sel = np.eye(nv)[list(tk.axis.tilts)]
            levels.append(("tilt", task(sel), tilt_ref))
        levels.append(("torso", task(refs["torso_jacobian"]), refs["torso"] - refs["torso_drift"]))
        # the CoM height is a weighted row of the posture level, as in the closed form
        hw = HEIGHT_WEIGHT
        posture_rows = np.vstack([hw * Jg[2:], np.eye(nv)[j]])
        posture_ref = np.concatenate([hw * (np.array([refs["height"]]) - dg[2:]), refs["posture"]])
        levels.append(("posture", task(posture_rows), posture_ref))
        F = np.zeros((nc, nv + nc))
        F[:, nv:] = np.eye(nc)
        levels.append(("force", F, np.zeros(nc)))
        # the forces in units of the robot's weight, so that accelerations and forces weigh alike in the levels
        scale = np.ones(nv + nc)
        scale[nv:] = self.weight
        E, T = E * scale, T * scale
        ineq.rows = [(f, C * scale, d) for f, C, d in ineq.rows]
        levels = [(name, G * scale if name != "force" else G, r) for name, G, r in levels]
        return red, E, e, T, t0, ineq, levels, tilt_ref, scale

    def compute(self, inp: Any) -> ControlOutput:
        """Torques [N m]."""
        red, E, e, T, t0, ineq, levels, tilt_ref, scale = self._problem(inp)
        x0 = np.linalg.lstsq(E, e, rcond=None)[0]
        Z = null_basis(E)
        C, d = ineq.stacked()
        x = self._closed(x0, Z, levels)
        used_qp = False
        if self.always_qp or (C.size and np.max(C @ x - d) > FEASIBILITY_TOL):
            x = self._ranked_qp(x0, Z, levels, ineq, inp.t)
            used_qp = True
        nv = red.M.shape[0]
        tau = T @ x + t0
        self.last = {"vdot": x[:nv], "force": x[nv:] * scale[nv:], "qp": used_qp}
        return ControlOutput(
            tau=tau, thdd_ref=x[:nv][self.act], base_ref=tilt_ref if tilt_ref is not None else np.zeros(0)
        )

    @staticmethod
    def _closed(x0: np.ndarray, Z: np.ndarray, levels: list) -> np.ndarray:
        x = x0.copy()
        for _name, G, r in levels:
            if Z.shape[1] == 0:
                break
            U, S, Vt = np.linalg.svd(G @ Z)
            # singular values against the level's own matrix, not the projected one: where the levels above
            # leave it no freedom, G Z is rounding, which must not be inverted
            rank = int(np.sum(S > 1e-10 * max(_norm(G), 1e-300))) if S.size else 0
            x = x + Z @ (Vt[:rank].T @ ((U[:, :rank].T @ (r - G @ x)) / S[:rank]))
            Z = Z @ Vt[rank:].T
        return x

    def _ranked_qp(self, x0: np.ndarray, Z: np.ndarray, levels: list, ineq: Inequalities, t: float) -> np.ndarray:
        """Eq. 3D-8, each level in whitened coordinates.

        With ``G Z = U S V^T`` (rank ``r`` by
        :data:`~uneven.controllers.spatial_tasks.NULL_TOL`), ``xi = V_r S_r^-1 eta + V_n zeta``, so the level's
        objective is ``1/2 |eta - U_r^T b|^2`` (identity Hessian) plus the proximal ``1/2 eps |zeta|^2``
        (:data:`REGULARIZATION`; ``zeta`` is chosen again by the later levels).
        """
        C, d = ineq.stacked()
        nrm = np.linalg.norm(C, axis=1)
        nrm[nrm == 0.0] = 1.0
        # rows of unit norm, each moved inside by INNER so that the solver's tolerance stays within the limits
        C, d = C / nrm[:, None], d / nrm - INNER
        x = x0.copy()
        for name, G, r in levels:
            if Z.shape[1] == 0:
                break
            U, S, Vt = np.linalg.svd(G @ Z)
            rank = int(np.sum(S > NULL_TOL * max(_norm(G), 1e-300))) if S.size else 0
            W = np.hstack([Vt[:rank].T / S[:rank], Vt[rank:].T])
            b = r - G @ x
            k = W.shape[1]
            P = np.diag(np.concatenate([np.ones(rank), np.full(k - rank, REGULARIZATION)]))
            q = np.concatenate([-(U[:, :rank].T @ b), np.zeros(k - rank)])
            CZW = C @ Z @ W
            # the earlier level's point is feasible up to the solver's tolerance: FEASIBILITY_TOL of slack;
            # rows of unit norm in the level's own coordinates (ProxQP's infeasibility test is scale-dependent)
            h = d - C @ x + FEASIBILITY_TOL
            rn = np.linalg.norm(CZW, axis=1)
            live = rn > 0.0
            try:
                y = solve_level(P, q, CZW[live] / rn[live, None], h[live] / rn[live], t, f"{self.name} ({name} level)")
            except QPError as exc:
                raise self._diagnose(exc, x, Z, ineq, t, name) from None
            x = x + Z @ (W @ y)
            Z = Z @ Vt[rank:].T
        return x

    def _diagnose(
        self, exc: QPError, x: np.ndarray, Z: np.ndarray, ineq: Inequalities, t: float, level: str
    ) -> QPError:
        """The error naming the constraint families that cannot hold (alone, or only together)."""
        bad = []
        k = Z.shape[1]
        for family in dict.fromkeys(f for f, _, _ in ineq.rows):
            C, d = ineq.stacked({family})
            Cz, hz = C @ Z, d - C @ x
            rn = np.linalg.norm(Cz, axis=1)
            live = rn > 0.0
            if np.any(hz[~live] < -FEASIBILITY_TOL):
                bad.append(family)
                continue
            try:
                solve_level(np.eye(k), np.zeros(k), Cz[live] / rn[live, None], hz[live] / rn[live], t, family)
            except QPError:
                bad.append(family)
        families = ", ".join(bad) if bad else "torque limits, joint ranges and contact wrench cones together"
        return QPError(t, "QP", f"{self.name} ({level} level)", f"infeasible: {families} cannot hold ({exc})")


KEYS = {
    **IC_KEYS,
    "torque_limit_scale": Field(
        "the torque limits are the URDF's effort limits times this [-] (inf: unlimited)",
        default=1.0,
        allow_inf=True,
        **POSITIVE,
    ),
    "joint_ranges": Field("keep every joint within the URDF's position limits (a constraint)", "bool", default=True),
}


def make(c: dict[str, Any], ctx: SpatialContext) -> tuple[SpatialInertialCouplingQP, dict[str, Any]]:
    """The controller from its keys (automatic gains filled), and its record."""
    c = resolve(dict(c), ctx)
    ctrl = SpatialInertialCouplingQP(
        gains_of(c), ctx.setup, ctx.control_period, float(c["torque_limit_scale"]), bool(c["joint_ranges"])
    )
    return ctrl, record(c)


TYPE = SpatialControllerType(
    "inertial-coupling-qp",
    "the spatial inertial-coupling tasks ranked (CoM > tilt > torso > posture) as a QP with torque limits, "
    "joint ranges and contact wrench cones (ProxQP)",
    KEYS,
    make,
)
