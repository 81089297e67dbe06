#!/usr/bin/env python3
"""Side-by-side: slap's planner against CasADi + IPOPT on exactly the same problem.

1. `slap plan SCENARIO --out DIR` writes DIR/plan.json with the solved instance.
2. This script rebuilds the chosen candidate's problem from plan.json alone (SPEC §3, the
   point robot `holonomic2d`): information cost tr(W(x̂_t) S_t) with the Lemma 1 weights of
   the range-bearing sensor (src/model/range_bearing.rs), effort uᵀVu, the obstacle barrier
   line integral with exactly slap's ellipses, axis points, M, q, n_s, eps and axis weight
   (src/planner/barrier.rs), the terminal equality and the saturation.
3. It validates the model: at slap's initial guess and at slap's solution the CasADi cost
   must equal slap's cost to `--validate-rtol` (default 1e-9) relative, else it stops.
4. It solves with IPOPT (multiple shooting, exact Hessian, MUMPS) from slap's initial guess,
   repeatedly, in the set-ups chosen by `--setups` (default `sx,mxjit`; the first is the
   reference of the wall-clock table row):
   - `sx`: the NLP written out in CasADi SX over all K stages (one flat expression graph),
     CasADi's SX virtual machine and its AD. The set-up a user reaches for first.
   - `sxjit`: the same SX functions JIT-compiled to C (`jit`, `compiler = shell`, gcc
     `-O3`). The generated C grows with the whole graph: half a minute (quiet) to 3 minutes
     (loaded) of gcc on `convex`, more than 16 minutes (50 MB of C) on `comparison`, so it
     is not in the default list.
   - `mx`: the multiple-shooting MX set-up. The stage cost (information term, effort and
     the barrier line integral of the segment) and the dynamics are small SX
     `ca.Function`s of ONE stage, with S_t (and, for moving obstacles, the stage's ellipse
     frame) as inputs, mapped over the K stages (`Function.map(K)`) in an MX NLP, so the
     graph is one call of each mapped function whatever K. CasADi's MX virtual machine
     and its AD on the MX graph.
   - `mxjit_ad`: `mx` with the nlpsol's functions (CasADi's AD derivatives included)
     JIT-compiled, gcc `-O3`.
   - `mxjit`: `mx` with the gradient and the exact Hessian of the Lagrangian assembled from
     CasADi's SX gradient and `hessian` of the one-stage function (mapped, then scattered by a
     constant sparse matrix), passed to nlpsol as `grad_f` / `hess_lag`, and everything
     JIT-compiled, gcc `-O3`. The fastest IPOPT found here (22–32% less CPU time than
     `mxjit_ad` on `comparison`, docs/realtime.md); its C is a loop over the stages (only the
     constant scatter matrices grow with K) and builds in under a minute.
   Each set-up's build time (nlpsol construction, JIT compile included) is reported
   separately from its solve times. It takes IPOPT's own `t_wall_total` and `t_proc_total`
   (CPU time), medians over `--repeats` solves. Before solving, the MX model is validated
   like the SX one (step 3), and the stage-assembled gradient and Hessian must equal
   CasADi's AD of the MX NLP at a perturbed point with random multipliers (same tolerance).
5. It feeds each set-up's IPOPT controls back to slap (`slap bench --instance SCENARIO
   --controls ...`), which re-evaluates them with slap's cost function, and times slap's
   solve of the same candidate (median of repeated solves, wall clock). slap's CPU time per
   solve is the marginal CPU time of the `slap bench --instance` child between two repeat
   counts (`--slap-repeats`, or more so that the two runs are at least 0.5 s of CPU time
   apart, and 5× that): set-up cancels. The CPU-time ratio IPOPT
   `t_proc_total` / slap CPU per solve is taken in `--rounds` interleaved rounds (in each,
   slap's marginal CPU time, then one IPOPT solve per set-up), and its median over the rounds
   is reported: on the 2-vCPU build VM both CPU times move with the VM's speed from minute
   to minute (the same slap binary measured 0.55–1.14 ms per solve within minutes,
   docs/realtime.md), and a ratio of two measurements seconds apart holds better than one of
   medians taken a minute apart.

Prints Markdown table rows and writes DIR/ipopt_comparison.json and DIR/ipopt_controls_SETUP.json
(the generated C is built in DIR/jit, removed at the end).
"""
import argparse
import json
import math
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np


def info_cost(p, inst, s):
    """tr(W(p) S) for the point robot (heading_index None): Σ_j g_rᵀ S g_r + g_bᵀ S g_b,
    g_r = p − L, g_b = (L_y − p_y, p_x − L_x); aggregated by sum or softmin."""
    costs = []
    for lx, ly in inst["landmarks"]:
        dx, dy = lx - p[0], ly - p[1]
        gr = (-dx, -dy)
        gb = (dy, -dx)
        c = 0
        for g in (gr, gb):
            for a in range(2):
                for b in range(2):
                    c = c + g[a] * s[a][b] * g[b]
        costs.append(c)
    agg = inst["info_aggregation"]
    if agg["kind"] == "sum":
        return sum(costs)
    tau = agg["temperature"]
    return -tau * ca.log(sum(ca.exp(-c / tau) for c in costs))


def phi(x, ellipses, b):
    """Φ(x) = M Σ_i [exp(−r_i^q) + w_axis Σ_k ‖x − a_ik‖⁻²], r_i = (x − c_i)ᵀ P_i (x − c_i)."""
    val = 0
    for e in ellipses:
        d0, d1 = x[0] - e["center"][0], x[1] - e["center"][1]
        P = e["p"]
        r = d0 * (P[0][0] * d0 + P[0][1] * d1) + d1 * (P[1][0] * d0 + P[1][1] * d1)
        r = ca.fmax(r, 0)
        rq = r * r if b["q"] == 2 else r ** b["q"]
        val = val + ca.exp(-rq)
        for ax, ay in e["axis_points"]:
            val = val + b["axis_weight"] / ((x[0] - ax) ** 2 + (x[1] - ay) ** 2)
    return val * b["weight"]


def segment_cost(xa, xb, ellipses, b):
    """(ℓ/n_s) Σ_s Φ(x_a + ((s − ½)/n_s)(x_b − x_a)), ℓ = sqrt(‖x_b − x_a‖² + ε²)."""
    if not ellipses:
        return 0
    ns = max(b["line_samples"], 1)
    d0, d1 = xb[0] - xa[0], xb[1] - xa[1]
    ell = ca.sqrt(d0 * d0 + d1 * d1 + b["eps"] ** 2)
    total = 0
    for k in range(ns):
        tau = (k + 0.5) / ns
        total = total + phi((xa[0] + tau * d0, xa[1] + tau * d1), ellipses, b)
    return ell / ns * total


# The smoothing length κ (m) of the belief clearance's hinge and cap (src/planner/clearance.rs,
# SMOOTH).
CLEARANCE_SMOOTH = 0.005


def clearance_cost(c, ellipses, s, cl):
    """The belief clearance at ball centre c for S_t = s, of which it reads the position block
    (src/planner/clearance.rs):
    w Σ_e softplus_κ(softmin_κ(z σ_n, m_max) − δ)², g = (c − c_e)ᵀP(c − c_e) − 1, q = P(c − c_e),
    δ = g / (2‖q‖) (inside an ellipse −m_max tanh(−δ/m_max)), σ_n² = qᵀ S q / ‖q‖². slap leaves out
    the terms of ellipses farther than m_max + 20κ (each below (e^{−20} κ)² w), this model keeps
    them."""
    kappa = CLEARANCE_SMOOTH
    z, w, m_max = cl["sigmas"], cl["weight"], cl["max"]
    total = 0
    for e in ellipses:
        d0, d1 = c[0] - e["center"][0], c[1] - e["center"][1]
        P = e["p"]
        q0 = P[0][0] * d0 + P[0][1] * d1
        q1 = P[1][0] * d0 + P[1][1] * d1
        qn2 = q0 * q0 + q1 * q1
        raw = (d0 * q0 + d1 * q1 - 1) / (2 * ca.sqrt(qn2))
        delta = ca.if_else(raw < 0, -m_max * ca.tanh(-raw / m_max), raw)
        qsq = q0 * (s[0][0] * q0 + s[0][1] * q1) + q1 * (s[1][0] * q0 + s[1][1] * q1)
        sigma = ca.sqrt(ca.fmax(qsq, 0) / qn2)
        m = -kappa * ca.log(ca.exp(-z * sigma / kappa) + ca.exp(-m_max / kappa))
        h = kappa * ca.log(1 + ca.exp((m - delta) / kappa))
        total = total + h * h
    return w * total


def clearance_on(inst):
    """The instance's belief clearance settings when the term is on, else None (records written
    before the field existed, or `[planner.clearance] sigmas = 0`: the paper's cost)."""
    cl = inst.get("clearance")
    if cl and cl["sigmas"] > 0 and cl["weight"] > 0 and cl["max"] > 0:
        return cl
    return None


def frame(frames, t):
    return frames[min(t, len(frames) - 1)]


def stage_costs(X, U, inst):
    """J split into (info, effort, obstacle), X a list of K+1 states, U a list of K controls; the
    obstacle term holds the barrier's line integral and the belief clearance at x_1 … x_K (the
    ellipses of frame t, S_t's position block), as slap's `cost.obstacle` does."""
    K = inst["horizon"]
    V = inst["effort_weight"]
    lam = inst["info_weight"]
    info = effort = obst = 0
    for t in range(K):
        effort = effort + sum(V[j] * U[t][j] ** 2 for j in range(len(V)))
    if lam > 0:
        for t in range(1, K + 1):
            info = info + lam * info_cost(X[t], inst, inst["moments"][t - 1])
    for ball, frames in zip(inst["balls"], inst["obstacles"]):
        if not frames:
            continue
        for t in range(1, K + 1):
            es = frame(frames, t - 1)
            obst = obst + segment_cost(X[t - 1], X[t], es, inst["barrier"])
        cl = clearance_on(inst)
        if cl:
            for t in range(1, K + 1):
                obst = obst + clearance_cost(X[t], frame(frames, t), inst["moments"][t - 1], cl)
    return info, effort, obst


def check_supported(inst):
    if inst["model"] != "holonomic2d":
        sys.exit(f"only holonomic2d instances are supported, got {inst['model']}")
    if any(b["offset"] != 0 for b in inst["balls"]):
        sys.exit("ball offsets need a heading: not supported")


def rollout(x0, U, dt):
    X = [list(x0)]
    for u in U:
        X.append([X[-1][0] + u[0] * dt, X[-1][1] + u[1] * dt])
    return X


def casadi_cost_at(inst, U):
    """The CasADi cost expression evaluated numerically at controls U (K × 2)."""
    Us = ca.SX.sym("u", inst["horizon"], 2)
    Ul = [[Us[t, 0], Us[t, 1]] for t in range(inst["horizon"])]
    X = rollout(inst["x_hat"], Ul, inst["dt"])
    terms = stage_costs(X, Ul, inst)
    f = ca.Function("J", [Us], [ca.vertcat(*[ca.SX(t) if not isinstance(t, ca.SX) else t for t in terms])])
    v = np.array(f(np.array(U))).ravel()
    return {"info": v[0], "effort": v[1], "obstacle": v[2], "total": float(v.sum())}


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def terminal_and_bounds(inst, X, K, g, lbg, ubg):
    """Appends the terminal equality x̂_K[goal] = x_g to (g, lbg, ubg) and returns the variable
    bounds (lbx, ubx) of w = (U, X) with the saturation: a box on U, or for the ball
    ‖u_t‖² ≤ r² (a constraint the caller adds per stage) the bound r² (else None)."""
    goal = inst["goal"]
    g.append(X[: len(goal), K] - ca.DM(goal))
    lbg += [0] * len(goal)
    ubg += [0] * len(goal)
    sat = inst["saturation"]
    lbx = [-ca.inf] * (2 * K + 2 * (K + 1))
    ubx = [ca.inf] * (2 * K + 2 * (K + 1))
    if sat["kind"] == "ball":
        return lbx, ubx, sat["radius"] ** 2
    for i in range(2 * K):
        lbx[i], ubx[i] = -sat["limit"], sat["limit"]
    return lbx, ubx, None


def build_nlp(inst):
    K, dt = inst["horizon"], inst["dt"]
    U = ca.SX.sym("U", 2, K)
    X = ca.SX.sym("X", 2, K + 1)
    Xl = [[X[0, t], X[1, t]] for t in range(K + 1)]
    Ul = [[U[0, t], U[1, t]] for t in range(K)]
    info, effort, obst = stage_costs(Xl, Ul, inst)
    J = info + effort + obst
    g, lbg, ubg = [], [], []
    # x̂_0 fixed, multiple-shooting defects x̂_{t+1} − f(x̂_t, u_t) = 0.
    g.append(X[:, 0] - ca.DM(inst["x_hat"]))
    lbg += [0, 0]
    ubg += [0, 0]
    for t in range(K):
        g.append(X[:, t + 1] - (X[:, t] + U[:, t] * dt))
        lbg += [0, 0]
        ubg += [0, 0]
    lbx, ubx, ball = terminal_and_bounds(inst, X, K, g, lbg, ubg)
    if ball is not None:
        for t in range(K):
            g.append(U[0, t] ** 2 + U[1, t] ** 2)
            lbg.append(-ca.inf)
            ubg.append(ball)
    w = ca.vertcat(ca.reshape(U, -1, 1), ca.reshape(X, -1, 1))
    nlp = {"x": w, "f": J, "g": ca.vertcat(*g)}
    return nlp, lbg, ubg, lbx, ubx


def frame_layout(inst):
    """The obstacle data of one stage, per ball: its ellipse frame at that stage.

    Returns (static, frames_per_stage, shape). With static obstacles (every ball has one
    frame, or all its frames are equal) the ellipses are constants of the stage function;
    otherwise each stage gets its frames as a parameter vector, which needs the same number
    of ellipses and of axis points per ellipse in every frame of a ball (`shape`)."""
    K = inst["horizon"]
    balls = [frames for frames in inst["obstacles"] if frames]
    static = all(all(f == frames[0] for f in frames) for frames in balls)
    shape = []
    for frames in balls:
        s = [len(e["axis_points"]) for e in frames[0]]
        if any([len(e["axis_points"]) for e in f] != s for f in frames):
            sys.exit("moving obstacle frames differ in shape: the MX stage function needs one layout")
        shape.append(s)
    per_stage = [[frame(frames, t) for frames in balls] for t in range(K)]
    return static, per_stage, shape


def pack_frames(frames):
    """One stage's ellipses (all balls) as a flat list: centre, P (row-major), axis points."""
    v = []
    for es in frames:
        for e in es:
            v += list(e["center"]) + [e["p"][0][0], e["p"][0][1], e["p"][1][0], e["p"][1][1]]
            v += [c for pt in e["axis_points"] for c in pt]
    return v


def unpack_frames(p, shape):
    """The inverse of pack_frames over a symbolic vector p: ellipses with SX entries."""
    out, i = [], 0
    for s in shape:
        es = []
        for n in s:
            c = [p[i], p[i + 1]]
            P = [[p[i + 2], p[i + 3]], [p[i + 4], p[i + 5]]]
            i += 6
            axis = [(p[i + 2 * k], p[i + 2 * k + 1]) for k in range(n)]
            i += 2 * n
            es.append({"center": c, "p": P, "axis_points": axis})
        out.append(es)
    return out


def build_nlp_mx(inst):
    """The multiple-shooting NLP in MX, built from small SX functions of one stage.

    stage(x_t, x_{t+1}, u_t, S_t[, frames_t]) -> [info, effort, obstacle] of stage t: λ tr(W(x_{t+1})
    S_t), u_tᵀ V u_t and the barrier line integral of the segment x_t → x_{t+1}, the same
    formulas as stage_costs (so the sum over t is J). dyn(x_t, u_t) = x_t + u_t dt. Both are
    mapped over the K stages, so the NLP's graph is one call of each mapped function and the
    generated C does not grow with K. Same variables w = [U(:); X(:)] and the same
    constraint order as build_nlp. Returns the NLP, its bounds, terms(w) (the 3 summed cost
    terms, an MX Function, for the model check) and {"hess_lag", "grad_f"}: the exact Hessian
    of the Lagrangian and the gradient assembled from per-stage SX derivatives (below)."""
    K, dt = inst["horizon"], inst["dt"]
    V, lam, b = inst["effort_weight"], inst["info_weight"], inst["barrier"]
    static, per_stage, shape = frame_layout(inst)
    xa, xb, u = ca.SX.sym("xa", 2), ca.SX.sym("xb", 2), ca.SX.sym("u", 2)
    s = ca.SX.sym("S", 4)  # S_t row-major
    ins = [xa, xb, u, s]
    data = [ca.DM([[m[0][0], m[0][1], m[1][0], m[1][1]] for m in inst["moments"]]).T]  # 4 × K
    if static:
        stage_frames = per_stage[0] if per_stage else []
    else:
        pf = ca.SX.sym("frames", len(pack_frames(per_stage[0])))
        ins.append(pf)
        data.append(ca.DM([pack_frames(f) for f in per_stage]).T)
        stage_frames = unpack_frames(pf, shape)
    info = lam * info_cost([xb[0], xb[1]], inst, [[s[0], s[1]], [s[2], s[3]]]) if lam > 0 else 0
    effort = sum(V[j] * u[j] ** 2 for j in range(len(V)))
    obst = 0
    for es in stage_frames:
        obst = obst + segment_cost([xa[0], xa[1]], [xb[0], xb[1]], es, b)
    cl = clearance_on(inst)
    if cl:
        # The clearance of x_{t+1} takes frame t + 1, the segment's barrier frame t: one layout
        # for both needs frames that do not move.
        if not static:
            sys.exit("the belief clearance with moving obstacles is not supported by the MX model")
        for es in stage_frames:
            obst = obst + clearance_cost([xb[0], xb[1]], es, [[s[0], s[1]], [s[2], s[3]]], cl)
    stage = ca.Function("stage", ins, [ca.vertcat(info, effort, obst)])
    x, uu = ca.SX.sym("x", 2), ca.SX.sym("u", 2)
    dyn = ca.Function("dyn", [x, uu], [x + uu * dt])
    sat_f = ca.Function("sat", [uu], [uu[0] ** 2 + uu[1] ** 2])

    U = ca.MX.sym("U", 2, K)
    X = ca.MX.sym("X", 2, K + 1)
    terms = stage.map(K)(X[:, :K], X[:, 1:], U, *data)  # 3 × K
    J = ca.sum1(ca.sum2(terms))
    g = [X[:, 0] - ca.DM(inst["x_hat"]), ca.reshape(X[:, 1:] - dyn.map(K)(X[:, :K], U), -1, 1)]
    lbg = [0] * (2 + 2 * K)
    ubg = [0] * (2 + 2 * K)
    lbx, ubx, ball = terminal_and_bounds(inst, X, K, g, lbg, ubg)
    if ball is not None:
        g.append(ca.reshape(sat_f.map(K)(U), -1, 1))
        lbg += [-ca.inf] * K
        ubg += [ball] * K
    w = ca.vertcat(ca.reshape(U, -1, 1), ca.reshape(X, -1, 1))
    nlp = {"x": w, "f": J, "g": ca.vertcat(*g)}

    # The exact Hessian of the Lagrangian, assembled from the stage Hessians. The only
    # nonlinear terms are the stage costs (weight lam_f) and the ball saturation u_t ᵀu_t
    # (multiplier mu_t, Hessian 2 mu_t I); the dynamics, x̂_0 and the goal are linear. The
    # 6 × 6 Hessian of one stage in (x_t, x_{t+1}, u_t) is CasADi's SX `hessian` of the stage
    # function, mapped over the K stages; a constant 0/1 matrix scatters (and sums, where
    # stages share x_t) its upper-triangle entries into the upper triangle IPOPT takes.
    z = ca.vertcat(xa, xb, u)
    hs = ca.hessian(ca.sum1(stage(*ins)), z)[0]
    pairs = [(i, j) for i, j in zip(*hs.sparsity().get_triplet()) if i <= j]
    hstage = ca.Function("hstage", ins, [ca.vertcat(*[hs[i, j] for i, j in pairs])])
    n, nl = 2 * K + 2 * (K + 1), len(pairs)
    src_rc = []  # (global row, global col, source index, coefficient)
    for t in range(K):
        gi = [2 * K + 2 * t, 2 * K + 2 * t + 1, 2 * K + 2 * t + 2, 2 * K + 2 * t + 3, 2 * t, 2 * t + 1]
        for k, (i, j) in enumerate(pairs):
            r, c = sorted((gi[i], gi[j]))
            src_rc.append((r, c, t * nl + k, 1.0))
    n_src = K * nl
    if ball is not None:
        sat_first = 2 + 2 * K + len(inst["goal"])  # index of mu_0 in lam_g
        for t in range(K):
            for i in (2 * t, 2 * t + 1):
                src_rc.append((i, i, n_src + t, 2.0))
        n_src += K
    entries = sorted({(c, r) for r, c, _, _ in src_rc})  # column-major, as CasADi stores them
    where = {rc: k for k, rc in enumerate(entries)}
    sp = ca.Sparsity.triplet(n, n, [r for _, r in entries], [c for c, _ in entries])
    A = ca.DM.zeros(len(entries), n_src)
    for r, c, s_i, coef in src_rc:
        A[where[(c, r)], s_i] = coef
    A = ca.sparsify(A)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", len(lbg))
    src_v = [ca.vec(hstage.map(K)(X[:, :K], X[:, 1:], U, *data)) * lam_f]
    if ball is not None:
        src_v.append(lam_g[sat_first:sat_first + K])
    hess = ca.MX(sp, ca.mtimes(A, ca.vertcat(*src_v)))
    p = ca.MX.sym("p", 0)
    hess_lag = ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [hess],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])

    # The gradient of J the same way: the stage function's value and SX gradient in z,
    # mapped, the gradients scattered (and summed over shared x_t) by a constant matrix.
    gstage = ca.Function("gstage", ins, [ca.sum1(stage(*ins)), ca.gradient(ca.sum1(stage(*ins)), z)])
    fk, gk = gstage.map(K)(X[:, :K], X[:, 1:], U, *data)  # 1 × K, 6 × K
    G = ca.DM.zeros(n, 6 * K)
    for t in range(K):
        gi = [2 * K + 2 * t, 2 * K + 2 * t + 1, 2 * K + 2 * t + 2, 2 * K + 2 * t + 3, 2 * t, 2 * t + 1]
        for k in range(6):
            G[gi[k], 6 * t + k] = 1.0
    grad_f = ca.Function("nlp_grad_f", [w, p], [ca.sum2(fk), ca.mtimes(ca.sparsify(G), ca.vec(gk))],
                         ["x", "p"], ["f", "grad_f_x"])
    derivs = {"hess_lag": hess_lag, "grad_f": grad_f}
    return nlp, lbg, ubg, lbx, ubx, ca.Function("terms", [w], [ca.sum2(terms)]), derivs


SETUPS = {
    "sx": "SX graph of all K stages, CasADi's SX virtual machine, CasADi's AD",
    "sxjit": "the sx functions JIT-compiled (gcc -O3)",
    "mx": "MX NLP of mapped one-stage SX functions, CasADi's MX virtual machine, CasADi's AD",
    "mxjit_ad": "the mx NLP's functions (CasADi's AD on the MX graph) JIT-compiled (gcc -O3)",
    "mxjit": "the mx NLP with its gradient and exact Hessian assembled from one-stage SX "
             "derivatives, everything JIT-compiled (gcc -O3)",
}


def check_mx(inst, cand, mx, opts, w0, rtol):
    """The MX model's checks: its cost terms against slap's at the initial guess and at slap's
    solution, and the stage-assembled gradient and Hessian of `mxjit` against CasADi's own AD
    of the MX NLP at a perturbed point with random multipliers. Stops on a mismatch."""
    nlp, lbg, _, _, _, terms, derivs = mx
    checks = []
    for label, U, ours in [
        ("initial guess", cand["initial_controls"], cand["initial_cost"]),
        ("slap solution", cand["controls"], cand["cost"]),
    ]:
        X = rollout(inst["x_hat"], U, inst["dt"])
        v = np.array(terms(np.concatenate([np.array(U).ravel(), np.array(X).ravel()]))).ravel()
        mine = {"info": v[0], "effort": v[1], "obstacle": v[2], "total": float(v.sum())}
        worst = max(rel(mine[k], ours[k]) for k in ("total", "info", "effort", "obstacle") if ours[k] != 0)
        checks.append({"at": f"{label} (MX)", "slap": ours["total"], "casadi": mine["total"], "max_rel_diff": worst})
        print(f"MX model check at {label}: slap {ours['total']:.12g}, casadi {mine['total']:.12g}, max rel diff {worst:.2e}")
        if worst > rtol:
            sys.exit(f"MX model differs from slap's cost at the {label} by {worst:.2e} > {rtol}: comparison meaningless")
    ad = ca.nlpsol("ad", "ipopt", nlp, opts)
    rng = np.random.default_rng(16)
    x = w0 + 0.01 * rng.standard_normal(w0.size)
    lam_g = rng.standard_normal(len(lbg))
    pairs = [(ad.get_function("nlp_grad_f")(x, [])[1], derivs["grad_f"](x, [])[1]),
             (ad.get_function("nlp_hess_l")(x, [], 1.7, lam_g), derivs["hess_lag"](x, [], 1.7, lam_g))]
    for what, (ref, mine) in zip(("gradient", "Hessian of the Lagrangian"), pairs):
        d = float(ca.norm_inf(ca.densify(ref - mine))) / max(float(ca.norm_inf(ca.densify(ref))), 1e-300)
        print(f"MX {what}: stage-assembled vs CasADi's AD, max diff / max entry {d:.2e}")
        if d > rtol:
            sys.exit(f"the stage-assembled {what} differs from CasADi's AD ({d:.2e})")
        checks.append({"at": f"{what} (mxjit vs AD)", "max_rel_diff": d})
    return checks


# Smallest marginal CPU time (ms) between the two `slap bench` runs of a round.
MARGINAL_CPU_MS = 500.0


def solve_setups(names, sx, mx, opts, jit, jit_dir, w0, K, repeats, out):
    """Builds every IPOPT set-up, then times them round-robin (one solve of each per round,
    `repeats` rounds), so a change of the machine's load hits all set-ups alike. Returns
    {name: measurements} and {name: (solver, bounds)} for the interleaved rounds (the
    solvers hold the JIT-compiled libraries)."""
    def jitted(f):
        """f (an MX Function) again, JIT-compiled with the nlpsol's options."""
        return ca.Function(f.name(), f.mx_in(), f.call(f.mx_in()), f.name_in(), f.name_out(), jit)

    solvers, setups = {}, {}
    for name in names:
        cwd = os.getcwd()
        os.chdir(jit_dir)
        try:
            t0 = time.perf_counter()
            if name == "sx":
                (nlp, lbg, ubg, lbx, ubx), extra = sx, {}
            elif name == "sxjit":
                (nlp, lbg, ubg, lbx, ubx), extra = sx, jit
            else:
                nlp, lbg, ubg, lbx, ubx, _, derivs = mx
                extra = {"mx": {}, "mxjit_ad": jit}.get(name)
                if name == "mxjit":
                    extra = jit | {k: jitted(f) for k, f in derivs.items()}
            solvers[name] = (ca.nlpsol("ipopt", "ipopt", nlp, opts | extra), (lbg, ubg, lbx, ubx))
            setups[name] = {"description": SETUPS[name], "build_s": time.perf_counter() - t0,
                            "t_wall_all_ms": [], "t_proc_all_ms": []}
        finally:
            os.chdir(cwd)
        print(f"IPOPT {name}: built in {setups[name]['build_s']:.2f} s")
    for _ in range(max(repeats, 1)):
        for name, (solver, (lbg, ubg, lbx, ubx)) in solvers.items():
            sol = solver(x0=w0, lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx)
            stats = solver.stats()
            st = setups[name]
            st["t_wall_all_ms"].append(stats["t_wall_total"] * 1e3)
            st["t_proc_all_ms"].append(stats["t_proc_total"] * 1e3)
            st.update({"iterations": stats["iter_count"], "status": stats["return_status"],
                       "cost_casadi": float(sol["f"]), "x": np.array(sol["x"]).ravel(),
                       "t_proc_functions_ms": {k[7:]: v * 1e3 for k, v in stats.items()
                                               if k.startswith("t_proc_nlp_")}})
    for name, st in setups.items():
        U_ip = st.pop("x")[: 2 * K].reshape(K, 2)
        ctrl = out / f"ipopt_controls_{name}.json"
        ctrl.write_text(json.dumps({"controls": U_ip.tolist()}))
        st["controls_file"] = ctrl.name
        st["t_wall_median_ms"] = statistics.median(st["t_wall_all_ms"])
        st["t_proc_median_ms"] = statistics.median(st["t_proc_all_ms"])
        print(f"IPOPT {name}: build {st['build_s']:.2f} s, wall {st['t_wall_median_ms']:.2f} ms, "
              f"cpu {st['t_proc_median_ms']:.2f} ms, {st['iterations']} iterations, "
              f"cost {st['cost_casadi']:.12g}, {st['status']}")
    return setups, solvers


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", help="scenario TOML (holonomic2d)")
    ap.add_argument("--slap", default="target/release/slap")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--repeats", type=int, default=5, help="IPOPT solves timed per set-up (round-robin)")
    ap.add_argument("--slap-repeats", type=int, default=51, help="slap solves timed")
    ap.add_argument("--rounds", type=int, default=5,
                    help="interleaved rounds of slap's marginal CPU time and one IPOPT solve per set-up; "
                         "the CPU ratio is the median of the rounds' ratios")
    ap.add_argument("--candidate", type=int, default=None,
                    help="candidate index of the first plan (as in plan.json); default: the chosen one")
    ap.add_argument("--validate-rtol", type=float, default=1e-9)
    ap.add_argument("--tol", type=float, default=1e-8, help="IPOPT tol")
    ap.add_argument("--setups", default="sx,mxjit",
                    help=f"comma-separated IPOPT set-ups, the first is the table's reference: {', '.join(SETUPS)} "
                         "(sxjit builds for 0.5-3 min on convex and over 16 min on comparison)")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    subprocess.run([a.slap, "plan", a.scenario, "--out", str(out), "--force"], check=True, stdout=subprocess.DEVNULL)
    plan = json.loads((out / "plan.json").read_text())
    inst = plan["instance"]
    check_supported(inst)
    ci = plan["chosen"] if a.candidate is None else a.candidate
    if not 0 <= ci < len(plan["candidates"]):
        sys.exit(f"--candidate {ci}: the first plan has {len(plan['candidates'])} candidates")
    cand = plan["candidates"][ci]
    K = inst["horizon"]

    # 1. Validate the model at slap's initial guess and at slap's solution.
    checks = []
    for label, U, ours in [
        ("initial guess", cand["initial_controls"], cand["initial_cost"]),
        ("slap solution", cand["controls"], cand["cost"]),
    ]:
        mine = casadi_cost_at(inst, U)
        worst = max(rel(mine[k], ours[k]) for k in ("total", "info", "effort") if ours[k] != 0)
        if ours["obstacle"] != 0:
            worst = max(worst, rel(mine["obstacle"], ours["obstacle"]))
        checks.append({"at": label, "slap": ours["total"], "casadi": mine["total"], "max_rel_diff": worst})
        print(f"model check at {label}: slap {ours['total']:.12g}, casadi {mine['total']:.12g}, max rel diff {worst:.2e}")
        if worst > a.validate_rtol:
            sys.exit(f"CasADi model differs from slap's cost at the {label} by {worst:.2e} > {a.validate_rtol}: comparison meaningless")

    # 2. IPOPT from the same initial guess (states: its rollout), exact Hessian.
    opts = {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "record_time": True,
        "ipopt.tol": a.tol,
        "ipopt.hessian_approximation": "exact",
        "ipopt.max_iter": 3000,
    }
    # The generated C, objects and libraries go to DIR/jit, removed at the end. (CasADi writes
    # an nlpsol's generated source to the working directory and leaves it there, so the
    # set-ups are built with DIR/jit as the working directory.)
    jit_dir = (out / "jit").resolve()
    jit_dir.mkdir(exist_ok=True)
    jit = {"jit": True, "compiler": "shell",
           "jit_options": {"flags": ["-O3"], "verbose": False, "directory": f"{jit_dir}/"}}
    U0 = np.array(cand["initial_controls"])
    X0 = np.array(rollout(inst["x_hat"], U0.tolist(), inst["dt"]))
    w0 = np.concatenate([U0.ravel(), X0.ravel()])  # column-major reshape of 2×K is row order of K×2
    names = [s for s in a.setups.split(",") if s]
    if not names or any(s not in SETUPS for s in names):
        sys.exit(f"--setups: choose from {', '.join(SETUPS)}")
    sx = build_nlp(inst) if any(s.startswith("sx") for s in names) else None
    mx = build_nlp_mx(inst) if any(s.startswith("mx") for s in names) else None
    if mx is not None:
        checks += check_mx(inst, cand, mx, opts, w0, a.validate_rtol)

    setups, solvers = solve_setups(names, sx, mx, opts, jit, jit_dir, w0, K, a.repeats, out)

    # 3. slap re-evaluates each set-up's controls and times its own solve of the same candidate.
    def slap_bench(ctrl, repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        r = subprocess.run(
            [a.slap, "bench", "--instance", a.scenario, "--candidate", str(ci), "--controls", str(out / ctrl),
             "--repeats", str(repeats)],
            check=True, capture_output=True, text=True)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
        return json.loads(r.stdout), cpu
    first = setups[names[0]]["controls_file"]

    # The marginal window is at least MARGINAL_CPU_MS of CPU time (more repeats for a fast
    # instance), so that the clock's granularity and a process's start-up noise stay small
    # against it: on `convex` (0.1 ms per solve) 51 → 255 solves are only 20 ms apart.
    ours = slap_bench(first, a.slap_repeats)[0]
    n = max(a.slap_repeats, math.ceil(MARGINAL_CPU_MS / (4 * ours["solve_median_ms"])))

    def slap_marginal_cpu_ms():
        """slap's marginal CPU time per solve: `n` and 5n solves."""
        ours, cpu_short = slap_bench(first, n)
        _, cpu_long = slap_bench(first, 5 * n)
        return ours, (cpu_long - cpu_short) * 1e3 / (4 * n)

    # Interleaved rounds: in each, slap's marginal CPU time and one IPOPT solve per set-up,
    # seconds apart, so that both sides of a round's ratio see the same phase of a machine
    # whose speed moves by the minute; the CPU ratio is the median of the rounds' ratios.
    def one_round():
        ours, slap_cpu = slap_marginal_cpu_ms()
        row = {"slap_cpu_ms": slap_cpu, "ipopt_t_proc_ms": {}}
        for name, (solver, (lbg, ubg, lbx, ubx)) in solvers.items():
            solver(x0=w0, lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx)
            row["ipopt_t_proc_ms"][name] = solver.stats()["t_proc_total"] * 1e3
        return ours, row

    rounds = []
    for _ in range(max(a.rounds, 1)):
        ours, row = one_round()
        rounds.append(row)
    # Release the solvers (and their JIT libraries) before their directory goes.
    solvers.clear()
    shutil.rmtree(jit_dir, ignore_errors=True)
    slap_cpu_ms = statistics.median(r["slap_cpu_ms"] for r in rounds)
    for name, st in setups.items():
        ev = (ours if name == names[0] else slap_bench(st["controls_file"], 1)[0])["controls_evaluation"]
        st.update({"cost_slap": ev["cost"]["total"], "terminal_residual_slap": ev["terminal_residual"],
                   "max_saturation_violation": ev["max_saturation_violation"],
                   "enters_obstacle": ev["enters_obstacle"],
                   "cost_rel_diff": (ours["cost"]["total"] - ev["cost"]["total"]) / abs(ev["cost"]["total"]),
                   "speedup_cpu_rounds": [r["ipopt_t_proc_ms"][name] / r["slap_cpu_ms"] for r in rounds],
                   "speedup_cpu": statistics.median(
                       r["ipopt_t_proc_ms"][name] / r["slap_cpu_ms"] for r in rounds),
                   "speedup_wall": st["t_wall_median_ms"] / ours["solve_median_ms"]})
    # The top-level "ipopt" entry is the first set-up (`sx` by default), as before.
    ref = setups[names[0]]
    result = {
        "scenario": plan["scenario"],
        "candidate": cand["label"],
        "horizon": K,
        "particles": len(inst["weights"]),
        "decision_variables_slap": ours["decision_variables"],
        "decision_variables_ipopt": 4 * K + 2,
        "model_checks": checks,
        "slap": {"cost": ours["cost"]["total"], "solve_median_ms": ours["solve_median_ms"],
                 "solve_p95_ms": ours["solve_p95_ms"], "repeats": ours["repeats"],
                 "solve_cpu_ms": slap_cpu_ms, "cpu_rounds": rounds,
                 "iterations": ours["iterations"], "status": ours["status"],
                 "terminal_residual": ours["terminal_residual"]},
        "ipopt": {"setup": names[0], "cost_casadi": ref["cost_casadi"], "cost_slap": ref["cost_slap"],
                  "terminal_residual_slap": ref["terminal_residual_slap"],
                  "max_saturation_violation": ref["max_saturation_violation"],
                  "enters_obstacle": ref["enters_obstacle"],
                  "t_wall_median_ms": ref["t_wall_median_ms"], "t_wall_all_ms": ref["t_wall_all_ms"],
                  "iterations": ref["iterations"], "status": ref["status"],
                  "casadi": ca.__version__, "setups": setups},
        "provenance": {k: ours[k] for k in ("version", "git_revision", "host", "cpu", "date")},
    }
    result["speedup"] = ref["speedup_wall"]
    result["cost_rel_diff"] = ref["cost_rel_diff"]
    result["speedup_cpu"] = {k: v["speedup_cpu"] for k, v in setups.items()}
    (out / "ipopt_comparison.json").write_text(json.dumps(result, indent=2))
    s, ip = result["slap"], result["ipopt"]
    label = f"{plan['scenario']} ({cand['label']})"
    print(f"IPOPT set-up {names[0]}, wall clock:")
    print("| scenario | K | N | slap cost | IPOPT cost (CasADi / slap's cost) | rel. diff | slap ms (median) | IPOPT ms (t_wall median) | IPOPT iters | speed-up |")
    print(f"| {label} | {K} | {result['particles']} | {s['cost']:.10g} | "
          f"{ip['cost_casadi']:.10g} / {ip['cost_slap']:.10g} | {result['cost_rel_diff']:.1e} | "
          f"{s['solve_median_ms']:.3f} | {ip['t_wall_median_ms']:.2f} | {ip['iterations']} | {result['speedup']:.1f}× |")
    print(f"CPU time (slap: {slap_cpu_ms:.3f} ms per solve, marginal, median of {len(rounds)} rounds; "
          f"the ratio: median of the rounds' ratios, "
          + ", ".join(f"{n} {min(st['speedup_cpu_rounds']):.1f}–{max(st['speedup_cpu_rounds']):.1f}×"
                      for n, st in setups.items()) + "):")
    print("| scenario | set-up | build [s] | IPOPT iters | IPOPT CPU / wall [ms] | CPU ratio IPOPT / slap | IPOPT cost (CasADi / slap's cost) | (slap − IPOPT)/IPOPT |")
    for name, st in setups.items():
        print(f"| {label} | {name} | {st['build_s']:.1f} | {st['iterations']} | {st['t_proc_median_ms']:.2f} / "
              f"{st['t_wall_median_ms']:.2f} | {st['speedup_cpu']:.1f}× | {st['cost_casadi']:.12g} / "
              f"{st['cost_slap']:.12g} | {st['cost_rel_diff']:.1e} |")


if __name__ == "__main__":
    main()
