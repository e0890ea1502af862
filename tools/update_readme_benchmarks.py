"""Write the benchmark tables of benchmarks/results/*.md into README.md (between the BENCH markers).

Run after the benchmark scripts: ``.venv/bin/python tools/update_readme_benchmarks.py``.
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
START, END = "<!-- BENCH:START", "<!-- BENCH:END -->"

SECTIONS = [
    ("bench_solver", "**The solver stack against Pink and the compiled floor** (`bench_solver.py`; same arm, same "
                     "requests, one run; the issue's goals in the last columns):"),
    ("bench_solver_stages", ""),
    ("bench_memory", "**Memory of a 300 s run at 1 kHz** (`bench_memory.py`; PNS with avoidance and the envelope):"),
    ("bench_kernel", "**The compiled kernel** (`bench_kernel.py`), median per call:"),
    ("bench_kinematics", "**Kinematics** (`bench_kinematics.py`), median per call:"),
    ("bench_pns", "**PNS step vs the baselines and Pink** (`bench_pns.py`), median per step, same URDF, same run:"),
    ("bench_min_singular_values", "**Batched σ_min** (`bench_min_singular_values.py`):"),
    ("bench_planner", "**Planner: a 10 s trajectory at 1 kHz** (`bench_planner.py`; goal ≤ 1 s — met by PNS with "
                      "configuration control and joint limits and by the baselines; **not** with the "
                      "singularity-distance layer on, which still runs 4–5× faster than real time):"),
    ("bench_planner_breakdown", ""),
    ("bench_scenarios", "**Scenarios × methods** (`bench_scenarios.py`; 1 kHz, closed-loop references with "
                        "K = 100/s; \"min d\" to the nearest manifold of the complete map; \"nearest\" names it):"),
    ("bench_envelope", "**The envelope on seeded random tasks, against Pink** (`bench_envelope.py`; regular starts, "
                       "constant twists of 4–10 cm/s and ≤ 0.3 rad/s, 3 s at 1 kHz, the same path for every method; "
                       "a violation is any step over a speed, acceleration or position limit):"),
    ("bench_conditioning", "**σ_min/σ_max at d = d_circ, per manifold** (`bench_conditioning.py`):"),
    ("bench_sim", "**Plans executed in MuJoCo** (`bench_sim.py`; torque-limited servos, gravity on):"),
    ("bench_planning", "**Planning on the map** (`bench_planning.py`; the 30 stored walking tasks: 3 s lines of E "
                       "along which the pseudo-inverse walks into the map; success = E within 1 mm of the line at "
                       "every sample, σ_min/σ_max ≥ 5·10⁻³ all along, no collision, the whole line; time = planning "
                       "time for plan_path, compute time of the 3 s run for the local methods; goal for plan_path: "
                       "median ≤ 2 s, max ≤ 20 s):"),
    ("bench_planning_motion", ""),
]


def table(name: str) -> str:
    lines = (RESULTS / f"{name}.md").read_text().strip().splitlines()
    return "\n".join(line for line in lines if not line.startswith("#"))


def main() -> None:
    readme = ROOT / "README.md"
    text = readme.read_text()
    a = text.index(START)
    a = text.index("\n", a) + 1
    b = text.index(END)
    body = "\n".join(f"{intro}\n\n{table(name)}\n" if intro else f"{table(name)}\n" for name, intro in SECTIONS)
    readme.write_text(text[:a] + "\n" + body + "\n" + text[b:])
    print(f"updated {readme}")


if __name__ == "__main__":
    main()
