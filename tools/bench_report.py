"""One source for every benchmark number: the tables of README.md and of the docs' benchmark page
are rendered from the result files the benchmark scripts write (``benchmarks/results/<name>.{md,json}``).

Each table is printed with the date, machine and commit of its run (from the JSON's ``meta``,
written by ``benchmarks/_common.run_metadata``) and the load average when it was recorded. A
result file without a date is an error: no undated number reaches the README.

In README.md a table sits between two markers, anywhere in the text::

    <!-- BENCH:bench_solver -->
    ... (written by this tool) ...
    <!-- /BENCH:bench_solver -->

Usage::

    .venv/bin/python tools/bench_report.py            # rewrite README.md's tables (make bench runs it)
    .venv/bin/python tools/bench_report.py --check    # exit 1 if README.md is not what the result files give
    .venv/bin/python tools/bench_report.py --docs F   # write the docs' benchmark page (Markdown) to F

A new benchmark slots in with one :data:`SECTIONS` entry (its file name, a title, one sentence on
what it measures) and a ``BENCH`` block where the README should show it.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
README = ROOT / "README.md"
BLOCK = re.compile(r"(<!-- BENCH:(?P<name>[\w.-]+) -->\n)(?P<body>.*?)(<!-- /BENCH:(?P=name) -->)", re.S)


@dataclass(frozen=True)
class Section:
    """One benchmark table: the result file's stem, its script, a title and what it measures."""

    name: str
    script: str
    title: str
    about: str


SECTIONS: dict[str, Section] = {s.name: s for s in (
    Section("bench_solver", "bench_solver.py", "The solver stack against Pink and the compiled floor",
            "same arm, same requests, one run; the goals it checks are in the last two columns"),
    Section("bench_solver_stages", "bench_solver.py", "Stages of a bare PNS step",
            "each stage timed alone, median"),
    Section("bench_pns", "bench_pns.py", "A PNS step against the baselines and Pink",
            "median per step, same URDF, same run; the goals it checks are in the last line"),
    Section("bench_kernel", "bench_kernel.py", "The compiled kernel", "median per call"),
    Section("bench_kinematics", "bench_kinematics.py", "Kinematics", "median per call"),
    Section("bench_min_singular_values", "bench_min_singular_values.py", "Batched σ_min",
            "configurations per second, RTR⁶ arm, frame E"),
    Section("bench_planner", "bench_planner.py", "The planner: a 10 s trajectory at 1 kHz",
            "wall time of the whole run per method, with and without the logged distance"),
    Section("bench_planner_breakdown", "bench_planner.py", "The planner's step, part by part", "median per call"),
    Section("bench_memory", "bench_memory.py", "Memory of a 300 s run at 1 kHz",
            "PNS with avoidance and the envelope, one fresh process per recording mode; RSS after − before"),
    Section("bench_scenarios", "bench_scenarios.py", "Scenarios × methods",
            "1 kHz, closed-loop references with K = 100/s; \"min d\" to the nearest manifold of the complete map, "
            "\"nearest\" names it"),
    Section("bench_envelope", "bench_envelope.py", "The envelope on seeded random tasks, against Pink",
            "regular starts, constant twists, 3 s at 1 kHz, the same path for every method; a violation is any "
            "step over a speed, acceleration or position limit"),
    Section("bench_conditioning", "bench_conditioning.py", "σ_min/σ_max at d = d_circ, per manifold",
            "random rays from members of each family of the complete map, cut where eq. (9) gives d = d_circ"),
    Section("bench_sim", "bench_sim.py", "Plans executed in MuJoCo", "torque-limited servos, gravity on"),
    Section("fig13_joint_limit", "fig13_joint_limit.py", "Fig. 13 reproduced: TL driven into its lower limit",
            "E commanded down at 5 cm/s, PNS with the joint-limit rows (eq. 8), TL braked in its 0.1 m zone"),
    Section("map_search", "map_search.py", "The numerical map against Table 1 and the complete map",
            "random-start search onto rank J < 6, every member checked by the SVD"),
    Section("bench_realtime", "bench_realtime.py", "Cost of a control step near the map, against Pink and mink",
            "seeded approach tasks through the map, 1 kHz through the Planner, wall time per tick (and the "
            "thread's CPU time, which leaves out the scheduler's preemptions), the median of "
            "three passes (their range in brackets: the machine is a shared VM); the goal: "
            "p99 ≤ Pink's p50 and max ≤ 5× Pink's p50 on the same arm"),
    Section("bench_realtime_machine", "bench_realtime.py", "The machine's own interruptions",
            "a loop that only reads the clock, 2 s before and after bench_realtime's runs: every gap over 5 µs is "
            "time the process did not run (the host's work in this VM, counted by the thread's CPU clock too)"),
    Section("bench_realtime_replay", "bench_realtime.py", "The slowest ticks, replayed",
            "one run of the middle approach task per arm; the slowest 1 % of its compiled calls and every 50th, each "
            "replayed 5 times on copies of its inputs: whether the tail is the step's work or the machine"),
    Section("bench_step_qp", "bench_step_qp.py", "The step QP's solvers on the same problems, through the gateway",
            "every QP step of seeded approach runs near the map; thread-CPU time per solve, what each returned"),
    Section("bench_step_tail", "bench_step_tail.py", "The compiled control step alone, by how the step ended",
            "every compiled step of seeded approach runs near the map, replayed; thread-CPU time per call, the "
            "minimum of four; relaxation 3: the safety rows and the task relaxed (the tail)"),
    Section("bench_distance", "bench_distance.py", "Distance to the map and the conditioning gradient",
            "the control loop's query against the previous implementation, µs per call"),
    Section("bench_map_tracking", "bench_map_tracking.py", "The tracked distance query against the query from q",
            "every tick of seeded approach runs, each family at radius 0.5 rad: thread-CPU µs per query, and where "
            "the two answers differ (farther: the rotation's delay; nearer: a foot point the query from q lost)"),
    Section("bench_planning", "bench_planning.py", "Planning a line of E on the map",
            "the 30 stored walking tasks: 3 s lines of E along which the pseudo-inverse walks into the map; success = "
            "E within 1 mm at every sample, σ_min/σ_max ≥ 5·10⁻³, no collision, the whole line"),
    Section("bench_planning_motion", "bench_planning.py", "Joint-space motions around the map",
            "plan_motion between seeded pairs whose straight joint line crosses the map"),
    Section("bench_first_plan", "bench_first_plan.py", "The first plan_motion of a process",
            "fresh processes with a warm bytecode cache, the same crossing pair; import = import pnskit, "
            "pnskit.plan and load_arm(); the first call pays once for numba's compiler context, the plan path's "
            "cached kernels, scipy.interpolate with TOPP-RA and OMPL, the second is the plan alone; target: a first "
            "call ≤ 0.5 s; blocks read and involuntary context switches of the first call tell disk reads from a "
            "busy machine"),
    Section("bench_first_plan_parts", "bench_first_plan.py", "The first plan_motion taken apart",
            "fresh processes that load each part on its own, in the order the first plan needs them; p50 over the "
            "processes; the CPU time is the process's (on a loaded machine the wall clock is a multiple of it)"),
    Section("bench_singular_starts", "bench_singular_starts.py", "plan_motion from singular starts",
            "the bundled arm's home pose and one seeded member of each Table 1 family to seeded goals (5 s search); "
            "the escape is the straight segment that leaves the map, σ_min/σ_max rising monotonically"),
    Section("bench_timing_quality", "bench_singular_starts.py", "Durations against the rest-to-rest bound",
            "plan_motion on seeded pairs whose straight joint line crosses the map (bench_planning.py's, seed 101); "
            "bound = max over joints of the "
            "bang-bang time of that joint alone over its |Δq| (no motion between the two is faster); "
            "searched path (est.) = the estimated time of the path the search and shortening left, before "
            "plan.detour; path bound = the same bound over each joint's total variation on the timed path "
            "(no timing of that path is faster), both in units of the bound"),
    Section("bench_mbm", "bench_mbm.py", "MotionBenchMaker's Panda set: plan_motion against OMPL + coal by hand",
            "the vendored MotionBenchMaker problems (benchmarks/data/mbm, the Panda with VAMP's 59 spheres), one run; "
            "wall time per problem end to end; the targets: every problem solved, median ≤ 20 ms, p95 ≤ 200 ms"),
    Section("bench_mbm_arms", "bench_mbm_arms.py", "MotionBenchMaker's UR5 and Fetch sets: plan_motion from their "
            "standard starts",
            "the vendored problems (benchmarks/data/mbm, converted by tools/mbm_convert.py; VAMP's sphere models), "
            "one run; UR5's standard start is singular (elbow straight) and left along an escape; wall time per "
            "problem end to end"),
    Section("bench_mbm_all", "bench_mbm.py", "MotionBenchMaker's Panda set, all 700 problems: plan_motion",
            "`bench_mbm.py --no-baseline --name bench_mbm_all`: every problem of the 7 scenes, plan_motion alone "
            "(the hand-assembled OMPL + coal takes up to 10 s a problem: see the table above for it), one run"),
    Section("bench_ik_limits", "bench_ik_limits.py", "IK inside the joint limits (proxsuite) against the unconstrained "
            "iteration",
            "BatchIK.solve_within (one ProxQP box-constrained least-squares QP a Newton step) and BatchIK.solve from "
            "the same 200 seeded starts toward 200 seeded poses; usable: converged and inside the limits; one step per "
            "start also solved by scipy's BVLS"),
    Section("bench_mbm_path", "bench_mbm_path.py", "plan_path through MotionBenchMaker's Panda scenes, against the "
            "same lines with no obstacle",
            "E's poses along a seeded, valid joint segment from each problem's goal (a feasible path by construction), "
            "planned in the scene and with no obstacle, one fresh call each; checked by Pinocchio's FK, numpy's SVD "
            "and coal"),
    Section("map_arms", "map_arms.py", "map_arm on five arms",
            "default search, seed 0; an independent singular set (other seeds, scipy least squares) and uniform "
            "random configurations as oracles"),
)}


class MissingMetadata(ValueError):
    """A result file that does not say when it was measured."""


def _json(name: str) -> dict:
    path = RESULTS / f"{name}.json"
    if not path.exists():
        return {}
    data = json.loads(path.read_text())
    return data if isinstance(data, dict) else {}


_MEASURED = re.compile(r"^Measured (?P<date>\d{4}-\d\d-\d\d(?: \d\d:\d\d UTC)?)(?: on (?P<machine>[^,;.]+(?:, [^,;.]*"
                       r"cores?)?))?")


def stamp(name: str) -> dict[str, str]:
    """``date``, ``machine``, ``commit`` and ``load`` of a result file's run.

    From the JSON's ``meta`` (or a bench's own ``machine`` block); a file written before
    commits were recorded falls back to its Markdown's ``Measured <date> on <machine>``
    line and says ``commit not recorded``.

    Raises:
        MissingMetadata: the files give no date.
    """
    data = _json(name)
    meta = data.get("meta") if isinstance(data.get("meta"), dict) else {}
    date = meta.get("measured") or meta.get("date")
    machine = meta.get("machine")
    if not machine and meta.get("cpus"):
        machine = f"{meta['cpus']} CPUs, Python {meta.get('python', '?')}"
    if not date:
        md = RESULTS / f"{name}.md"
        for line in md.read_text().splitlines() if md.exists() else ():
            m = _MEASURED.match(line.strip())
            if m:
                date, machine = m["date"], machine or m["machine"]
                break
    if not date:
        raise MissingMetadata(f"benchmarks/results/{name}.* says nowhere when it was measured; rerun "
                              f"benchmarks/{SECTIONS[name].script if name in SECTIONS else name}")
    load = meta.get("load_average") or []
    commit = meta.get("commit")
    if not commit:
        committed = _committed_in(name)
        commit = "not recorded" + (f" (the result was committed in {committed})" if committed else "")
    versions = meta.get("versions") or {}
    return {"date": str(date), "machine": str(machine or "machine not recorded"), "commit": str(commit),
            "load": "/".join(f"{x:.2f}" for x in load) if load else "",
            "versions": ", ".join(f"{k} {v}" for k, v in versions.items()) if isinstance(versions, dict) else ""}


def _committed_in(name: str) -> str:
    """The last commit that changed the result's JSON (or Markdown), for files that predate recorded commits."""
    for ext in ("json", "md"):
        try:
            out = subprocess.run(["git", "log", "-1", "--format=%h", "--", f"benchmarks/results/{name}.{ext}"],
                                 cwd=ROOT, capture_output=True, text=True, timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""
        if out:
            return out
    return ""


def table(name: str) -> str:
    """The result's Markdown without its title and date lines (the report prints its own)."""
    if name == "fig13_joint_limit":
        return _fig13_table()
    lines = (RESULTS / f"{name}.md").read_text().strip().splitlines()
    dropped = [ln for ln in lines if (ln.startswith("#") and not ln.startswith("## ")) or _MEASURED.match(ln.strip())]
    keep = [f"**{ln.lstrip('#').strip()}**" if ln.startswith("## ") else _escape_pipes(ln)
            for ln in lines if ln not in dropped]
    while keep and not keep[0].strip():
        keep.pop(0)
    return "\n".join(keep).strip()


_RULE = re.compile(r"^\|(\s*:?-+:?\s*\|)+$")


def _escape_pipes(line: str) -> str:
    """A table row with the pipes *inside* its cells (``|q̇|``) escaped, so that they do not split cells.

    Cell separators stand at the ends of the row or between spaces; any other pipe is content.
    """
    if not line.startswith("|") or _RULE.match(line.strip()):
        return line
    inner = line[1:-1] if line.rstrip().endswith("|") else line[1:]
    cells = re.split(r"(?<=\s)\|(?=\s)", inner)
    cells = [re.sub(r"(?<!\\)\|", r"\\|", c) for c in cells]
    return "|" + "|".join(cells) + ("|" if line.rstrip().endswith("|") else "")


def _fig13_table() -> str:
    d = _json("fig13_joint_limit")
    rows = [
        ("closest approach to the limit", f"{1e3 * (d['min_q_m'] - d['limit_m']):.3f} mm above it"),
        ("limit crossed", "yes" if d["crossed_limit"] else "no"),
        ("TL enters its zone at", f"{d['zone_entry_s']:.2f} s"),
        ("TL speed at the start / the end", f"{d['initial_qdot_m_s']:.4f} / {d['final_qdot_m_s']:.2e} m/s"),
        ("max |q̈| of TL", f"{d['max_abs_qddot_m_s2']:.3g} m/s²"),
        ("largest step-to-step change of q̈", f"{d['max_step_change_qddot_m_s2']:.2g} m/s² (dt = {d['dt_s']:g} s)"),
        ("max task error ‖J q̇ − ẋ‖", f"{d['max_task_error']:.1e} (m/s, rad/s)"),
    ]
    return "\n".join(["| quantity | value |", "|---|---|", *(_escape_pipes(f"| {a} | {b} |") for a, b in rows)])


def render(name: str, titled: bool = True) -> str:
    """One table with its title (unless a heading gives it), what it measures, and when, where and at
    which commit it was measured."""
    s = SECTIONS[name]
    st = stamp(name)
    where = f"Measured {st['date']} on {st['machine']}, commit {st['commit']}"
    if st["load"]:
        where += f"; load average {st['load']} (a shared machine: compare rows of one table, not tables)"
    if st["versions"]:
        where += f"; packages {st['versions']}"
    what = f"**{s.title}** (`benchmarks/{s.script}`; {s.about})." if titled else f"`benchmarks/{s.script}`: {s.about}."
    return f"{what}\n\n{where}.\n\n{table(name)}\n"


def update_readme(text: str) -> str:
    """``text`` with every ``BENCH`` block rendered anew from the result files."""
    unknown = [m["name"] for m in BLOCK.finditer(text) if m["name"] not in SECTIONS]
    if unknown:
        raise KeyError(f"README.md has BENCH blocks with no section: {', '.join(unknown)}; known: "
                       f"{', '.join(SECTIONS)}")
    return BLOCK.sub(lambda m: f"{m.group(1)}{render(m['name'])}{m.group(4)}", text)


def docs_page() -> str:
    """The docs' benchmark page: every section, in :data:`SECTIONS` order."""
    head = ("# Benchmarks\n\nEvery table on this page is rendered at build time from the result file its script "
            "writes (`benchmarks/results/<name>.{json,md}`), with the date, machine and commit of its run — the "
            "same tables as in the README (`tools/bench_report.py`). `make bench` reruns the scripts and rewrites "
            "both.\n")
    return head + "".join(f"\n## {s.title}\n\n{render(n, titled=False)}" for n, s in SECTIONS.items()
                          if (RESULTS / f"{n}.json").exists() or (RESULTS / f"{n}.md").exists())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if README.md's tables are not the result files'")
    ap.add_argument("--docs", type=Path, help="write the docs' benchmark page to this file")
    args = ap.parse_args(argv)
    if args.docs:
        args.docs.parent.mkdir(parents=True, exist_ok=True)
        args.docs.write_text(docs_page())
        return 0
    text = README.read_text()
    new = update_readme(text)
    if args.check:
        if new != text:
            print("README.md's benchmark tables differ from benchmarks/results/: run tools/bench_report.py",
                  file=sys.stderr)
            return 1
        return 0
    README.write_text(new)
    print(f"updated {README} ({len(BLOCK.findall(new))} tables)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
