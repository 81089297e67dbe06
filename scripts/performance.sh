#!/usr/bin/env bash
# Regenerates every number and plot of docs/performance.md:
#   1. `slap bench --json`          the fixed suite            -> OUT/bench.json
#   2. `slap bench --scaling OUT`   the scaling experiments    -> OUT/scaling.json, scaling.svg/png
#   3. bench/ipopt/compare.py       slap vs CasADi + IPOPT     -> OUT/ipopt-*/ipopt_comparison.json
#      (set-ups IPOPT_SETUPS, default `sx,mxjit`: CasADi's SX VM and the JIT-compiled MX
#      multiple shooting; `sxjit` builds for over 16 min on comparison, see compare.py)
#   4. the tables between the <!-- BEGIN x --> / <!-- END x --> markers of docs/performance.md
#      and docs/img/performance-scaling.{svg,png}.
# Usage: scripts/performance.sh [OUT] (default out/performance). Run it on a quiet machine:
# every number is a wall-clock time, except the IPOPT CPU-time table (IPOPT's t_proc_total
# against slap's marginal CPU time per solve). SKIP_IPOPT=1 skips step 3 (keeps the IPOPT tables).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/performance}"
mkdir -p "$out" docs/img
cargo build --release --quiet
slap=target/release/slap

echo "== suite"
"$slap" bench --json > "$out/bench.json"
echo "== scaling"
"$slap" bench --scaling "$out" > "$out/scaling.txt"
cp "$out/scaling.svg" docs/img/performance-scaling.svg
cp "$out/scaling.png" docs/img/performance-scaling.png

if [ "${SKIP_IPOPT:-0}" != 1 ]; then
  venv=bench/ipopt/.venv
  [ -x "$venv/bin/python" ] || bench/ipopt/setup.sh "$venv"
  for s in convex comparison; do
    echo "== IPOPT: $s"
    "$venv/bin/python" bench/ipopt/compare.py "scenarios/$s.toml" --slap "$slap" --out "$out/ipopt-$s" \
      --setups "${IPOPT_SETUPS:-sx,mxjit}"
  done
fi

echo "== docs/performance.md"
python3 - "$out" <<'PY'
import json, re, sys
from pathlib import Path
out = Path(sys.argv[1])
doc = Path("docs/performance.md")
text = doc.read_text()

def put(name, body):
    global text
    pat = re.compile(rf"(<!-- BEGIN {name} -->\n).*?(<!-- END {name} -->)", re.S)
    if not pat.search(text):
        sys.exit(f"marker {name} missing in {doc}")
    text = pat.sub(lambda m: m.group(1) + body + m.group(2), text)

b = json.loads((out / "bench.json").read_text())
prov = f"slap {b['version']} (`{b['git_revision'][:12]}`), {b['cpu']} ({b['cpus']} logical CPUs), host {b['host']}, {b['date']}, {b['profile']} build"
rows = ["| name | median [ms] | p95 [ms] | iterations |", "|---|---:|---:|---:|"]
for r in b["results"]:
    rows.append(f"| `{r['name']}` | {r['median_ms']:.4f} | {r['p95_ms']:.4f} | {r['iterations']} |")
filt = {r["name"]: r for r in b["results"]}
per = [f"N = {n}: {filt[f'filter/update_n{n}']['median_ms'] * 1e6 / n:.0f} ns" for n in (100, 1000, 10000, 100000)]
put("suite", f"Measured: {prov}.\n\n" + "\n".join(rows) + "\n\nFilter update per particle per landmark (1 landmark): " + ", ".join(per) + ".\n")

s = json.loads((out / "scaling.json").read_text())
rows = ["| series | swept | points (x: median ms) | log-log slope |", "|---|---|---|---:|"]
for ser in s["series"]:
    pts = ", ".join(f"{p['x']:g}: {p['median_ms']:.3g}" + (f" ({p['solver_iterations']} it)" if p["solver_iterations"] is not None else "") for p in ser["points"])
    rows.append(f"| `{ser['name']}` — {ser['description']} | {ser['x_label']} | {pts} | {ser['log_log_slope']:.2f} |")
put("scaling", f"Measured: slap `{s['git_revision'][:12]}`, {s['cpu']}, {s['date']}.\n\n" + "\n".join(rows) + "\n")

rows = ["| instance | K | N | slap cost | IPOPT cost (CasADi) | IPOPT cost (slap's cost fn) | (slap − IPOPT)/IPOPT | model check (max rel. diff) | slap solve, median [ms] | IPOPT t_wall, median [ms] | IPOPT iterations | speed-up |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
cpu = ["| instance | IPOPT set-up | build [s] | IPOPT iterations | IPOPT CPU (t_proc), median [ms] | IPOPT t_wall, median [ms] | slap CPU per solve, median of the rounds [ms] | CPU ratio IPOPT / slap, median of the rounds (range) | (slap − IPOPT)/IPOPT |",
       "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
found = False
for name in ("convex", "comparison"):
    f = out / f"ipopt-{name}" / "ipopt_comparison.json"
    if not f.exists():
        continue
    found = True
    r = json.loads(f.read_text())
    chk = max(c["max_rel_diff"] for c in r["model_checks"])
    rows.append(f"| {r['scenario']} ({r['candidate']}) | {r['horizon']} | {r['particles']} | {r['slap']['cost']:.10g} | {r['ipopt']['cost_casadi']:.10g} | {r['ipopt']['cost_slap']:.10g} | {r['cost_rel_diff']:.1e} | {chk:.1e} | {r['slap']['solve_median_ms']:.3f} | {r['ipopt']['t_wall_median_ms']:.2f} | {r['ipopt']['iterations']} | {r['speedup']:.1f}× |")
    for k, st in r["ipopt"]["setups"].items():
        cpu.append(f"| {r['scenario']} ({r['candidate']}) | `{k}` | {st['build_s']:.1f} | {st['iterations']} | {st['t_proc_median_ms']:.2f} | {st['t_wall_median_ms']:.2f} | {r['slap']['solve_cpu_ms']:.3f} | {st['speedup_cpu']:.1f}× ({min(st['speedup_cpu_rounds']):.1f}–{max(st['speedup_cpu_rounds']):.1f}×) | {st['cost_rel_diff']:.1e} |")
    ver = f"casadi {r['ipopt']['casadi']}, slap `{r['provenance']['git_revision'][:12]}`, {r['provenance']['cpu']}, {r['provenance']['date']}"
if found:
    put("ipopt", f"Measured: {ver}. Wall clock, IPOPT set-up `{r['ipopt']['setup']}`:\n\n" + "\n".join(rows)
        + "\n\nCPU time, every IPOPT set-up (build time apart; the ratio is the median over "
        + f"{len(r['slap']['cpu_rounds'])} interleaved rounds of slap's marginal CPU time and one IPOPT solve "
        + "per set-up, `bench/ipopt/compare.py --rounds`; see `docs/realtime.md`):\n\n" + "\n".join(cpu) + "\n")
doc.write_text(text)
print("updated", doc)
PY
