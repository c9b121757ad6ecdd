#!/usr/bin/python3
"""The scipy peer (bench/peers/README.md): the full formulation and the
seed paper's baseline written from docs/ARCHITECTURE.md and the solver headers'
documented model, solved with scipy.optimize.least_squares (finite-difference
Jacobians, as a user would call it). Reads a problem written by
`peers_pointcal solve`, writes its solutions and solve times (CPU time, median of N) as JSON.

    /usr/bin/python3 peer_scipy.py PROBLEM.json RESULT.json [--repeat N]

Units mm and rad; T_a_b maps b to a. Vectorised over records with numpy.
"""
import json
import math
import sys
import time

import numpy as np
from scipy.optimize import least_squares


def rodrigues(w):
    """Rotation matrices of rotation vectors w (..., 3); analytic in w, so
    complex-step derivatives pass through it (no abs, no norm)."""
    w = np.asarray(w)
    theta2 = np.sum(w * w, axis=-1)[..., None, None]
    K = np.zeros(w.shape[:-1] + (3, 3), dtype=w.dtype)
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    small = np.abs(theta2) < 1e-16
    theta = np.sqrt(np.where(small, 1.0, theta2))
    a = np.where(small, 1.0 - theta2 / 6.0, np.sin(theta) / theta)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(theta)) / theta**2)
    return np.eye(3) + a * K + b * (K @ K)


def mount_basis(d):
    """e1, e2 about the unit laser direction d: e1 from the flange axis least
    aligned with d (first such axis on ties), e2 = d x e1."""
    d = d / np.linalg.norm(d)
    e1 = np.eye(3)[int(np.argmin(np.abs(d)))]
    e1 = e1 - e1.dot(d) * d
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(d, e1), d


class Cell:
    def __init__(self, problem):
        robot = problem["robot"]
        self.mdh = robot["convention"] == "mdh"
        joints = robot["joints"]
        self.n = len(joints)
        self.d = np.array([j["d"] for j in joints], float)
        self.a = np.array([j["a"] for j in joints], float)
        self.alpha = np.array([j["alpha"] for j in joints], float)
        self.theta_offset = np.array([j["theta_offset"] for j in joints], float)
        self.T_base_link0 = np.array(robot["T_base_link0"], float)
        self.T_linkN_flange = np.array(robot["T_linkN_flange"], float)
        laser = problem["laser"]
        self.laser_origin = np.array(laser["origin"], float)
        self.e1, self.e2, self.laser_dir = mount_basis(np.array(laser["direction"], float))
        self.laser_tol = laser["tolerance"]
        self.psd_ids = [p["id"] for p in problem["psds"]]
        self.T_fixture_psd = np.array([p["T_fixture_psd"] for p in problem["psds"]], float)
        self.psd_tol = [p["tolerance"] for p in problem["psds"]]
        self.targets = {t["id"]: [self.psd_ids.index(c) for c in t["chain"]] for t in problem["targets"]}
        self.target_index = {t["id"]: k for k, t in enumerate(problem["targets"])}
        self.noise = problem["noise"]
        self.options = problem["options"]
        self.starts = [np.array(s, float) for s in problem["starts"]]
        self.prepare(problem["records"])

    def prepare(self, records):
        """Each record's chain up to its last lit PSD; records with none lit are skipped."""
        kept = []
        for r in records:
            chain = self.targets[r["target"]]
            read = {p["id"]: (p["x"], p["y"], p.get("reads", 1)) for p in r["psd"]}
            lit = [self.psd_ids[c] in read for c in chain]
            if not any(lit):
                continue
            last = max(k for k, on in enumerate(lit) if on)
            kept.append((r, chain[: last + 1], lit[: last + 1], read))
        self.R = len(kept)
        self.q = np.array([k[0]["joints"] for k in kept], float)
        self.target_of = np.array([self.target_index[k[0]["target"]] for k in kept])
        self.K = max(len(k[1]) for k in kept)
        self.chain = -np.ones((self.R, self.K), int)
        self.lit = np.zeros((self.R, self.K), bool)
        self.reading = np.zeros((self.R, self.K, 2))
        # Device reads averaged into each reading, per residual column (x, y):
        # that reading's variance is psd_mm^2 / reads (CONTRACT.md section 5).
        self.reads = np.ones((self.R, 2 * self.K))
        for i, (r, chain, lit, read) in enumerate(kept):
            for k, c in enumerate(chain):
                self.chain[i, k] = c
                self.lit[i, k] = lit[k]
                if lit[k]:
                    x, y, reads = read[self.psd_ids[c]]
                    if not (isinstance(reads, int) and reads >= 1):
                        raise ValueError(f"record {r['id']}: reads of {self.psd_ids[c]} must be an integer >= 1, got {reads}")
                    self.reading[i, k] = (x, y)
                    self.reads[i, 2 * k:2 * k + 2] = reads
        # Whitening groups: records with the same count of lit readings.
        self.groups = {}
        for i in range(self.R):
            cols = [2 * k + c for k in range(self.K) if self.lit[i, k] for c in (0, 1)]
            self.groups.setdefault(len(cols), []).append((i, cols))
        self.groups = {L: (np.array([g[0] for g in v]), np.array([g[1] for g in v])) for L, v in self.groups.items()}
        used = set(int(c) for c in self.chain.ravel() if c >= 0)
        tol_ok = lambda t: t is not None and t["position_mm"] > 0 and t["angle_rad"] > 0
        self.free_psd = [k for k in range(len(self.psd_ids))
                         if self.options["free_psd_geometry"] and k in used and tol_ok(self.psd_tol[k])]
        self.free_laser = bool(self.options["free_laser_mount"] and tol_ok(self.laser_tol))
        self.free_joints = [j for j in range(self.n) if j not in self.options["fixed_joints"]]

    def flange(self, theta):
        """R (R, 3, 3), p (R, 3) of T_base_flange at joint angles theta = q + delta."""
        th = theta + self.theta_offset
        R = np.broadcast_to(self.T_base_link0[:3, :3], (len(th), 3, 3)).copy()
        p = np.broadcast_to(self.T_base_link0[:3, 3], (len(th), 3)).copy()
        for i in range(self.n):
            ct, st = np.cos(th[:, i]), np.sin(th[:, i])
            ca, sa, a, d = math.cos(self.alpha[i]), math.sin(self.alpha[i]), self.a[i], self.d[i]
            L = np.zeros((len(th), 3, 3), dtype=th.dtype)
            if not self.mdh:  # Rz(theta) Tz(d) Tx(a) Rx(alpha)
                L[:, 0, 0], L[:, 0, 1], L[:, 0, 2] = ct, -st * ca, st * sa
                L[:, 1, 0], L[:, 1, 1], L[:, 1, 2] = st, ct * ca, -ct * sa
                L[:, 2, 1], L[:, 2, 2] = sa, ca
                t = np.stack([a * ct, a * st, np.full_like(ct, d)], axis=1)
            else:  # Rx(alpha) Tx(a) Rz(theta) Tz(d)
                L[:, 0, 0], L[:, 0, 1] = ct, -st
                L[:, 1, 0], L[:, 1, 1], L[:, 1, 2] = st * ca, ct * ca, -sa
                L[:, 2, 0], L[:, 2, 1], L[:, 2, 2] = st * sa, ct * sa, ca
                t = np.tile([a, -sa * d, ca * d], (len(th), 1))
            p = p + np.einsum("rij,rj->ri", R, t)
            R = R @ L
        p = p + R @ self.T_linkN_flange[:3, 3]
        R = R @ self.T_linkN_flange[:3, :3]
        return R, p

    def unpack(self, x, R_ref, fixture_only=False):
        """delta (n), R_base_fixture, t_base_fixture, psd deviations (P, 4), laser deviation (4)."""
        delta = np.zeros(self.n, dtype=x.dtype)
        psd_dev = np.zeros((len(self.psd_ids), 4), dtype=x.dtype)
        laser_dev = np.zeros(4, dtype=x.dtype)
        k = 0
        if not fixture_only:
            delta[self.free_joints] = x[: len(self.free_joints)]
            k = len(self.free_joints)
        Rf = rodrigues(x[k : k + 3]) @ R_ref
        tf = x[k + 3 : k + 6]
        k += 6
        if not fixture_only:
            for p in self.free_psd:
                psd_dev[p] = x[k : k + 4]
                k += 4
            if self.free_laser:
                laser_dev = x[k : k + 4]
        return delta, Rf, tf, psd_dev, laser_dev

    def crossings(self, theta, Rf, tf, psd_dev, laser_dev):
        """Predicted minus read, (R, K, 2) (zero where not lit)."""
        dtype = np.result_type(theta, Rf, tf, psd_dev, laser_dev)  # complex during complex steps
        Rb, pb = self.flange(theta.astype(dtype))
        o_f = self.laser_origin + laser_dev[0] * self.e1 + laser_dev[1] * self.e2
        u_f = rodrigues(laser_dev[2] * self.e1 + laser_dev[3] * self.e2) @ self.laser_dir
        origin = pb + Rb @ o_f
        u = Rb @ u_f
        # PSD frames in the base: T_base_fixture * T_fixture_psd * Trans(x, y, 0) * Rot([tx, ty, 0]).
        tilt = np.zeros((len(self.psd_ids), 3), dtype=psd_dev.dtype)
        tilt[:, :2] = psd_dev[:, 2:]
        shift = np.zeros((len(self.psd_ids), 3), dtype=psd_dev.dtype)
        shift[:, :2] = psd_dev[:, :2]
        R_fp = self.T_fixture_psd[:, :3, :3] @ rodrigues(tilt)
        t_fp = self.T_fixture_psd[:, :3, 3] + np.einsum("pij,pj->pi", self.T_fixture_psd[:, :3, :3], shift)
        R_bp = Rf @ R_fp
        t_bp = t_fp @ Rf.T + tf
        out = np.zeros((self.R, self.K, 2), dtype=dtype)
        for k in range(self.K):
            m = self.chain[:, k] >= 0
            c = self.chain[m, k]
            n = R_bp[c, :, 2]
            o, v = origin[m], u[m]
            t = np.einsum("ri,ri->r", n, t_bp[c] - o) / np.einsum("ri,ri->r", n, v)
            hit = o + t[:, None] * v
            local = np.einsum("rji,rj->ri", R_bp[c], hit - t_bp[c])
            out[m, k] = local[:, :2] - self.reading[m, k]
            origin = origin.copy()
            u = u.copy()
            origin[m] = hit
            u[m] = v - 2 * np.einsum("ri,ri->r", v, n)[:, None] * n
        return out.reshape(self.R, 2 * self.K)

    def update_weights(self, delta, Rf, tf, psd_dev, laser_dev):
        """W per record with W^T W = (s_psd^2 / N + s_q^2 J_q J_q^T)^-1 (N: diagonal of each
        reading's reads), J_q by central differences."""
        theta = self.q + delta
        s_psd2, s_q2 = self.noise["psd_mm"] ** 2, self.noise["joint_rad"] ** 2
        h = 1e-6
        J = np.zeros((self.R, 2 * self.K, self.n))
        if s_q2 > 0:
            for j in range(self.n):
                e = np.zeros(self.n)
                e[j] = h
                J[:, :, j] = (self.crossings(theta + e, Rf, tf, psd_dev, laser_dev)
                              - self.crossings(theta - e, Rf, tf, psd_dev, laser_dev)) / (2 * h)
        self.W = {}
        for L, (rows, cols) in self.groups.items():
            Jg = J[rows[:, None], cols]  # (G, L, n)
            variance = s_psd2 / self.reads[rows[:, None], cols]  # (G, L)
            C = variance[:, :, None] * np.eye(L) + s_q2 * Jg @ np.swapaxes(Jg, 1, 2)
            self.W[L] = np.linalg.inv(np.linalg.cholesky(C))  # W = L^-1: W^T W = C^-1

    def whitened(self, x, R_ref, fixture_only=False):
        delta, Rf, tf, psd_dev, laser_dev = self.unpack(x, R_ref, fixture_only)
        raw = self.crossings(self.q + delta, Rf, tf, psd_dev, laser_dev)
        parts = [np.einsum("gij,gj->gi", self.W[L], raw[rows[:, None], cols]).ravel()
                 for L, (rows, cols) in self.groups.items()]
        if not fixture_only:
            for p in self.free_psd:
                t = self.psd_tol[p]
                parts.append(psd_dev[p] / np.array([t["position_mm"]] * 2 + [t["angle_rad"]] * 2))
            if self.free_laser:
                t = self.laser_tol
                parts.append(laser_dev / np.array([t["position_mm"]] * 2 + [t["angle_rad"]] * 2))
        return np.concatenate(parts)


def complex_step(fun):
    """The Jacobian of fun by complex steps: exact to rounding, one complex
    evaluation per column (finite differences lose ~1e-8 relative, which the
    flat delta_6 / laser-mount direction amplifies past 1e-8 rad)."""
    h = 1e-30
    def jac(x, *args):
        J = None
        for j in range(len(x)):
            xc = x.astype(complex)
            xc[j] += 1j * h
            col = fun(xc).imag / h
            if J is None:
                J = np.empty((len(col), len(x)))
            J[:, j] = col
        return J
    return jac


JACOBIAN = "complex"


def lsq(fun, x0, **kw):
    jac = complex_step(fun) if JACOBIAN == "complex" else JACOBIAN
    return least_squares(fun, x0, jac=jac, method="trf", ftol=1e-15, xtol=1e-15, gtol=1e-15, max_nfev=20000, **kw)


def solve_full(cell):
    """Stage 1: fixture pose alone from each start, offsets and deviations at
    zero, weights at the start; stage 2: everything, the weights recomputed
    at the estimate before each of `weight_updates` solves."""
    zero_psd, zero_laser = np.zeros((len(cell.psd_ids), 4)), np.zeros(4)
    best = None
    evaluations = 0
    for start in cell.starts:
        R_ref, t0 = start[:3, :3], start[:3, 3]
        cell.update_weights(np.zeros(cell.n), R_ref, t0, zero_psd, zero_laser)
        x0 = np.concatenate([np.zeros(3), t0])
        r = lsq(lambda x: cell.whitened(x, R_ref, True), x0)
        evaluations += r.nfev
        if best is None or r.cost < best[0]:
            best = (r.cost, rodrigues(r.x[:3]) @ R_ref, r.x[3:6])
    _, R_ref, t = best
    x = np.concatenate([np.zeros(len(cell.free_joints)), np.zeros(3), t,
                        np.zeros(4 * len(cell.free_psd) + (4 if cell.free_laser else 0))])
    for _ in range(cell.options["weight_updates"]):
        cell.update_weights(*cell.unpack(x, R_ref))
        r = lsq(lambda v: cell.whitened(v, R_ref), x)
        evaluations += r.nfev
        # Re-centre the rotation so the next pass starts at a zero increment.
        delta, Rf, tf, psd_dev, laser_dev = cell.unpack(r.x, R_ref)
        k = len(cell.free_joints)
        x = r.x.copy()
        x[k : k + 3] = 0.0
        R_ref = Rf
    delta, Rf, tf, psd_dev, laser_dev = cell.unpack(x, R_ref)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = Rf, tf
    return {
        "converged": bool(r.success),
        "offsets": delta.tolist(),
        "T_base_fixture": T.tolist(),
        "psd_deviation": [psd_dev[p].tolist() if p in cell.free_psd else None for p in range(len(cell.psd_ids))],
        "laser_deviation": laser_dev.tolist() if cell.free_laser else None,
        "cost": float(r.cost),
        "iterations": int(evaluations),
    }


def solve_paper(cell):
    """Midpoints of the common perpendiculars of record pairs of different
    targets aimed at the same first PSD, minus each group's mean; nominal
    laser; bounded least squares on all offsets from zero."""
    opts = cell.options["paper"]
    def lines(delta):
        R, p = cell.flange(cell.q + delta)
        d = cell.laser_dir / np.linalg.norm(cell.laser_dir)
        return p + R @ cell.laser_origin, R @ d
    o0, u0 = lines(np.zeros(cell.n))
    first = cell.chain[:, 0]
    pairs = []
    for i in range(cell.R):
        for j in range(i + 1, cell.R):
            if cell.target_of[i] == cell.target_of[j] or first[i] != first[j]:
                continue
            if np.linalg.norm(np.cross(u0[i], u0[j])) < math.sin(opts["parallel_tolerance_rad"]):
                continue
            pairs.append((i, j))
    if len(pairs) > opts["max_pairs"]:
        stride = len(pairs) / opts["max_pairs"]
        pairs = [pairs[int(k * stride)] for k in range(opts["max_pairs"])]
    I = np.array([p[0] for p in pairs])
    J = np.array([p[1] for p in pairs])
    group_ids = []
    for i in I:
        if first[i] not in group_ids:
            group_ids.append(first[i])
    group = np.array([group_ids.index(first[i]) for i in I])
    G = np.zeros((len(group_ids), len(pairs)))
    G[group, np.arange(len(pairs))] = 1.0
    G /= G.sum(axis=1, keepdims=True)

    def residual(delta):
        o, u = lines(delta)
        o1, u1, o2, u2 = o[I], u[I], o[J], u[J]
        w = o1 - o2
        b = np.einsum("ri,ri->r", u1, u2)
        d = np.einsum("ri,ri->r", u1, w)
        e = np.einsum("ri,ri->r", u2, w)
        den = 1.0 - b * b
        s, t = (b * e - d) / den, (e - b * d) / den
        mid = 0.5 * ((o1 + s[:, None] * u1) + (o2 + t[:, None] * u2))
        return (mid - (G @ mid)[group]).ravel()

    bound = opts["bound_rad"]
    jac = complex_step(residual) if JACOBIAN == "complex" else JACOBIAN
    r = least_squares(residual, np.zeros(cell.n), jac=jac, bounds=(-bound, bound), method="trf",
                      ftol=1e-15, xtol=1e-15, gtol=1e-15, max_nfev=20000)
    return {"converged": bool(r.success), "offsets": r.x.tolist(), "cost": float(r.cost),
            "iterations": int(r.nfev)}


def timed(repeat, solve):
    times = []
    for _ in range(repeat):
        start = time.process_time()
        out = solve()
        times.append(time.process_time() - start)
    return {"solution": out, "time_s": float(np.median(times)), "times_s": times}


def main(argv):
    if len(argv) not in (3, 5) or (len(argv) == 5 and argv[3] != "--repeat"):
        sys.exit("usage: peer_scipy.py PROBLEM.json RESULT.json [--repeat N]")
    repeat = int(argv[4]) if len(argv) == 5 else 3
    start = time.process_time()
    with open(argv[1]) as f:
        problem = json.load(f)
    cell = Cell(problem)
    parse_s = time.process_time() - start
    out = {"tool": "scipy", "version": __import__("scipy").__version__, "records": cell.R, "parse_s": parse_s,
           "full": timed(repeat, lambda: solve_full(cell)), "paper": timed(repeat, lambda: solve_paper(cell))}
    with open(argv[2], "w") as f:
        json.dump(out, f, indent=1)


if __name__ == "__main__":
    main(sys.argv)
