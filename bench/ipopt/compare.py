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
4. It solves with IPOPT (multiple shooting, exact Hessian) from slap's initial guess,
   repeatedly, in two set-ups: CasADi's SX virtual machine, and the same SX functions
   JIT-compiled to C (`jit`, `compiler = shell`, gcc `-O3`; the build time is reported
   separately). It takes IPOPT's own `t_wall_total` and `t_proc_total` (CPU time).
5. It feeds IPOPT's controls back to slap (`slap bench --instance SCENARIO --controls ...`),
   which re-evaluates them with slap's cost function and times slap's solve of the same
   candidate (median of repeated solves, wall clock). slap's CPU time per solve is the
   marginal CPU time of the `slap bench --instance` child between two repeat counts
   (`--slap-repeats` and 5× that): set-up cancels, so the ratio holds on a loaded machine.

Prints a Markdown table row and writes DIR/ipopt_comparison.json.
"""
import argparse
import json
import math
import statistics
import resource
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


def frame(frames, t):
    return frames[min(t, len(frames) - 1)]


def stage_costs(X, U, inst):
    """J split into (info, effort, obstacle), X a list of K+1 states, U a list of K controls."""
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
    goal = inst["goal"]
    g.append(X[: len(goal), K] - ca.DM(goal))
    lbg += [0] * len(goal)
    ubg += [0] * len(goal)
    sat = inst["saturation"]
    lbx = [-ca.inf] * (2 * K + 2 * (K + 1))
    ubx = [ca.inf] * (2 * K + 2 * (K + 1))
    if sat["kind"] == "ball":
        for t in range(K):
            g.append(U[0, t] ** 2 + U[1, t] ** 2)
            lbg.append(-ca.inf)
            ubg.append(sat["radius"] ** 2)
    else:
        for i in range(2 * K):
            lbx[i], ubx[i] = -sat["limit"], sat["limit"]
    w = ca.vertcat(ca.reshape(U, -1, 1), ca.reshape(X, -1, 1))
    nlp = {"x": w, "f": J, "g": ca.vertcat(*g)}
    return nlp, lbg, ubg, lbx, ubx


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", help="scenario TOML (holonomic2d)")
    ap.add_argument("--slap", default="target/release/slap")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--repeats", type=int, default=5, help="IPOPT solves timed")
    ap.add_argument("--slap-repeats", type=int, default=51, help="slap solves timed")
    ap.add_argument("--validate-rtol", type=float, default=1e-9)
    ap.add_argument("--tol", type=float, default=1e-8, help="IPOPT tol")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    subprocess.run([a.slap, "plan", a.scenario, "--out", str(out), "--force"], check=True, stdout=subprocess.DEVNULL)
    plan = json.loads((out / "plan.json").read_text())
    inst = plan["instance"]
    check_supported(inst)
    ci = plan["chosen"]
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
    nlp, lbg, ubg, lbx, ubx = build_nlp(inst)
    opts = {
        "ipopt.print_level": 0,
        "print_time": False,
        "record_time": True,
        "ipopt.tol": a.tol,
        "ipopt.hessian_approximation": "exact",
        "ipopt.max_iter": 3000,
    }
    U0 = np.array(cand["initial_controls"])
    X0 = np.array(rollout(inst["x_hat"], U0.tolist(), inst["dt"]))
    w0 = np.concatenate([U0.ravel(), X0.ravel()])  # column-major reshape of 2×K is row order of K×2
    setups = {}
    for name, extra in [
        ("sx", {}),
        ("jit", {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O3"], "verbose": False}}),
    ]:
        t0 = time.perf_counter()
        solver = ca.nlpsol("ipopt", "ipopt", nlp, opts | {"ipopt.sb": "yes"} | extra)
        build_s = time.perf_counter() - t0
        walls, cpus, sol, stats = [], [], None, None
        for _ in range(max(a.repeats, 1)):
            sol = solver(x0=w0, lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx)
            stats = solver.stats()
            walls.append(stats["t_wall_total"] * 1e3)
            cpus.append(stats["t_proc_total"] * 1e3)
        setups[name] = {"build_s": build_s, "t_wall_median_ms": statistics.median(walls),
                        "t_proc_median_ms": statistics.median(cpus), "t_wall_all_ms": walls,
                        "t_proc_all_ms": cpus, "iterations": stats["iter_count"],
                        "status": stats["return_status"], "cost_casadi": float(sol["f"])}
        print(f"IPOPT {name}: build {build_s:.2f} s, wall {setups[name]['t_wall_median_ms']:.2f} ms, "
              f"cpu {setups[name]['t_proc_median_ms']:.2f} ms, {stats['iter_count']} iterations")
    times = setups["sx"]["t_wall_all_ms"]
    w = np.array(sol["x"]).ravel()
    U_ip = w[: 2 * K].reshape(K, 2)
    f_ip = float(sol["f"])
    ctrl_file = out / "ipopt_controls.json"
    ctrl_file.write_text(json.dumps({"controls": U_ip.tolist()}))

    # 3. slap re-evaluates IPOPT's controls and times its own solve of the same candidate.
    def slap_bench(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        r = subprocess.run(
            [a.slap, "bench", "--instance", a.scenario, "--candidate", str(ci), "--controls", str(ctrl_file),
             "--repeats", str(repeats)],
            check=True, capture_output=True, text=True)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
        return json.loads(r.stdout), cpu
    ours, cpu_short = slap_bench(a.slap_repeats)
    _, cpu_long = slap_bench(5 * a.slap_repeats)
    slap_cpu_ms = (cpu_long - cpu_short) * 1e3 / (4 * a.slap_repeats)
    ev = ours["controls_evaluation"]
    result = {
        "scenario": plan["scenario"],
        "candidate": cand["label"],
        "horizon": K,
        "particles": len(inst["weights"]),
        "decision_variables_slap": ours["decision_variables"],
        "decision_variables_ipopt": int(nlp["x"].shape[0]),
        "model_checks": checks,
        "slap": {"cost": ours["cost"]["total"], "solve_median_ms": ours["solve_median_ms"],
                 "solve_p95_ms": ours["solve_p95_ms"], "repeats": ours["repeats"],
                 "solve_cpu_ms": slap_cpu_ms,
                 "iterations": ours["iterations"], "status": ours["status"],
                 "terminal_residual": ours["terminal_residual"]},
        "ipopt": {"cost_casadi": f_ip, "cost_slap": ev["cost"]["total"],
                  "terminal_residual_slap": ev["terminal_residual"],
                  "max_saturation_violation": ev["max_saturation_violation"],
                  "enters_obstacle": ev["enters_obstacle"],
                  "t_wall_median_ms": statistics.median(times), "t_wall_all_ms": times,
                  "iterations": stats["iter_count"], "status": stats["return_status"],
                  "casadi": ca.__version__, "setups": setups},
        "provenance": {k: ours[k] for k in ("version", "git_revision", "host", "cpu", "date")},
    }
    s, ip = result["slap"], result["ipopt"]
    result["speedup"] = ip["t_wall_median_ms"] / s["solve_median_ms"]
    result["speedup_cpu"] = {k: v["t_proc_median_ms"] / slap_cpu_ms for k, v in setups.items()}
    result["cost_rel_diff_jit"] = (s["cost"] - setups["jit"]["cost_casadi"]) / abs(setups["jit"]["cost_casadi"])
    result["cost_rel_diff"] = (s["cost"] - ip["cost_slap"]) / abs(ip["cost_slap"])
    (out / "ipopt_comparison.json").write_text(json.dumps(result, indent=2))
    print("| scenario | K | N | slap cost | IPOPT cost (CasADi / slap's cost) | rel. diff | slap ms (median) | IPOPT ms (t_wall median) | IPOPT iters | speed-up |")
    print(f"| {plan['scenario']} ({cand['label']}) | {K} | {result['particles']} | {s['cost']:.10g} | "
          f"{ip['cost_casadi']:.10g} / {ip['cost_slap']:.10g} | {result['cost_rel_diff']:.1e} | "
          f"{s['solve_median_ms']:.3f} | {ip['t_wall_median_ms']:.2f} | {ip['iterations']} | {result['speedup']:.1f}× |")
    j = setups["jit"]
    print("| scenario | slap CPU ms/solve | IPOPT SX CPU ms | IPOPT JIT CPU ms (build s) | CPU speed-up SX / JIT | JIT cost rel. diff |")
    print(f"| {plan['scenario']} ({cand['label']}) | {slap_cpu_ms:.3f} | {setups['sx']['t_proc_median_ms']:.2f} | "
          f"{j['t_proc_median_ms']:.2f} ({j['build_s']:.1f}) | {result['speedup_cpu']['sx']:.1f}× / "
          f"{result['speedup_cpu']['jit']:.1f}× | {result['cost_rel_diff_jit']:.1e} |")


if __name__ == "__main__":
    main()
