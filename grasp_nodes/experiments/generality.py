"""`grasp generality`: how well each skill does across its object class (issue #18, §6.2).

For every skill, N objects are drawn from the skill's class (config/object_classes.yaml,
`object_sampler`) and each is tried twice with `trial.run_trial`: at the nominal pose
(offset 0) and at one offset drawn inside the skill's basin (the basin the class file names
for it, with its source: measured by `grasp reproduce` where the project has one, else
assumed). Skills that share a class and a basin get the same objects, offsets and trial seeds,
so reactive vs feed-forward and contact-relative vs open-loop are compared pair by pair.

Per skill and condition: success rate with a 95 % Wilson interval, the failures by outcome,
the worst objects. Per pair of skills run on the same class and basin (the thesis' pairs of
COMPARISONS in their order, any other such pair too, without a thesis claim), per condition,
the paired measures of grasp_nodes.experiments.paired: final success and primary-grasp success
(exact McNemar on the discordant pairs) and the object's displacement before the lift
(Wilcoxon signed-rank). Files in DIR: trials.jsonl (appended as trials finish; a re-run of
the same seed and class file resumes, also with more skills or a larger N: object i does not
depend on N), objects/ (the generated mesh and compound files), results.json, results.csv,
generality.png, summary.md (written once every trial is done). Trials run on the sweep executors
(`sweep.make_executor`: local spawn pool or Dask); every trial's seed comes from (seed, class,
object index, condition) only, so the same command gives the same numbers.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grasp_nodes.core.errors import ConfigError, SkillError
from grasp_nodes.core.object_classes import Basin, ClassCatalog, load_object_classes
from grasp_nodes.core.stats import wilson_interval
from grasp_nodes.experiments import basin_rules, paired, sweep
from grasp_nodes.experiments.cells import primary_success
from grasp_nodes.experiments.object_sampler import (
    SampledObject,
    object_rng,
    sample_objects,
    stable_key,
)
from grasp_nodes.experiments.paired import mcnemar_p  # noqa: F401 (generality.mcnemar_p)

CONDITIONS = ("nominal", "offset")
N_WORST = 5
SPEC_FILE, PLOT_FILE, SUMMARY_FILE, OBJECTS_DIR = (
    "generality.json", "generality.png", "summary.md", "objects")
# The thesis' comparisons (issue #18 "Done when"): the first skill should beat the second at
# offsets inside the basin.
COMPARISONS = (
    ("reactive_align_grasp", "feed_forward_grasp",
     "§2.6: the reactive algorithm 'significantly increases the range of acceptable "
     "positioning offsets'"),
    ("contact_relative_close", "open_loop_close",
     "§5.4.3: with contact-relative control 'the admissible offset ... was larger than both "
     "open loop cases'"),
)
# which paired measures each thesis pair's claim is about: §2.6 compares the SDM skills'
# success basins (and forces, on the peg; the benchmark's free objects carry none), not how far
# the hand moves the object; §5.4.3 names all three (admissible offset in the primary grasp,
# "because the fingers stopped against the object rather than pushing it way")
CLAIMED_MEASURES = {
    ("reactive_align_grasp", "feed_forward_grasp"): ("success",),
    ("contact_relative_close", "open_loop_close"): paired.MEASURES,
}
CSV_COLUMNS = ("key", "skill", "object_index", "condition", "kind", "dx_m", "dy_m", "dyaw_rad",
               "seed", "success", "outcome", "reason", "object", "primary_success",
               "close_displacement_m")


class GeneralityError(sweep.SweepError):
    """The benchmark could not finish (trials raised, DIR holds another run, ...)."""


# ----------------------------------------------------------------------------- spec


@dataclass(frozen=True)
class GeneralitySpec:
    """What to run: skills (in order), objects per skill, base seed, the class file."""

    skills: tuple[str, ...]
    n: int
    seed: int = 0
    classes_path: str | None = None  # None: config/object_classes.yaml
    trial_fn: str | None = None  # "module:function" stand-in (tests); None: trial.run_trial

    def catalog(self) -> ClassCatalog:
        return load_object_classes(self.classes_path)

    def classes_digest(self) -> str:
        cat = self.catalog()
        return hashlib.sha256(Path(cat.path).read_bytes()).hexdigest()[:16]

    def run_identity(self) -> dict:
        """What finished trials depend on (not the skill list or N: see the module doc)."""
        return {"seed": self.seed, "classes_sha256": self.classes_digest(),
                "trial_fn": self.trial_fn or sweep.DEFAULT_TRIAL_FN}

    def fingerprint(self) -> str:
        text = json.dumps(self.run_identity(), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def to_dict(self) -> dict:
        return {"skills": list(self.skills), "n": self.n, **self.run_identity()}


def default_skills(catalog: ClassCatalog | None = None) -> tuple[str, ...]:
    """Every skill with a declared class, in the class file's order."""
    return tuple((catalog or load_object_classes()).skills)


def validate_spec(spec: GeneralitySpec) -> ClassCatalog:
    """Unknown skills, skills without a class, bad N: an error before anything is written."""
    from grasp_nodes.core.skills.base import get_skill_class  # skill registry: ~1.2 s of import

    if not isinstance(spec.n, int) or isinstance(spec.n, bool) or spec.n < 1:
        raise ConfigError(f"--n must be an integer >= 1 (got {spec.n!r})")
    if not spec.skills:
        raise ConfigError("no skills to run")
    catalog = spec.catalog()
    for skill in spec.skills:
        cls = get_skill_class(skill)  # SkillError on an unknown name
        oc = catalog.for_skill(skill)
        if oc is None:
            raise SkillError(f"skill {skill!r} has no object class in {catalog.path}; "
                             f"skills with one: {', '.join(catalog.skills)}")
        if not cls.supports(oc.hand):
            raise ConfigError(f"class {oc.name!r} is for hand {oc.hand!r}, which skill "
                              f"{skill!r} does not run on ({list(cls.hands)})")
    return catalog


# ----------------------------------------------------------------------------- tasks


def draw_offset(basin: Basin, rng: np.random.Generator, object_yaw: float) -> list[float]:
    """One offset (dx, dy, dyaw) inside the basin; an object-frame basin is turned by the
    object's yaw into the trial's world frame (Basin.frame)."""
    def u(r: tuple[float, float]) -> float:
        return float(rng.uniform(*r)) if r[1] > r[0] else float(r[0])

    dx, dy, dyaw = u(basin.x), u(basin.y), u(basin.yaw)
    if basin.shape == "cross":  # measured along one axis at a time: stay on that axis
        if rng.random() < 0.5:
            dy = 0.0
        else:
            dx = 0.0
    if basin.frame == "object":
        c, s = math.cos(object_yaw), math.sin(object_yaw)
        dx, dy = c * dx - s * dy, s * dx + c * dy
    return [round(dx, 5), round(dy, 5), round(dyaw, 5)]


def trial_seed(seed: int, class_name: str, index: int, condition: str) -> int:
    ss = np.random.SeedSequence(int(seed), spawn_key=(
        stable_key(class_name), int(index), CONDITIONS.index(condition), 7))
    return int(ss.generate_state(1, dtype=np.uint32)[0] & 0x7FFFFFFF)


def trial_key(skill: str, index: int, condition: str) -> str:
    return f"{skill}/{index}/{condition}"


def make_tasks(spec: GeneralitySpec, catalog: ClassCatalog, cache_dir: Path) -> list[dict]:
    """Every trial, skill by skill, object by object, nominal then offset."""
    samples: dict[str, list[SampledObject]] = {}
    tasks = []
    for skill in spec.skills:
        cls, basin = catalog.for_skill(skill), catalog.basin_for_skill(skill)
        if cls.name not in samples:
            samples[cls.name] = sample_objects(cls, catalog.density_kg_m3, spec.n, spec.seed,
                                               cache_dir)
        for obj in samples[cls.name]:
            rng = object_rng(spec.seed, f"{cls.name}/{basin.name}", 2, obj.index)
            computed, offset = object_offset(basin, skill, cls.hand, obj, rng)
            offsets = {"nominal": [0.0, 0.0, 0.0], "offset": offset}
            for cond in CONDITIONS:
                if offsets[cond] is None:  # empty computed basin: no offset trial
                    continue
                tasks.append({"key": trial_key(skill, obj.index, cond), "skill": skill,
                              "hand": cls.hand, "class": cls.name, "basin": basin.name,
                              "object_index": obj.index, "condition": cond,
                              "offset": offsets[cond], "object": obj.spec,
                              "object_info": obj.to_dict(),
                              "object_basin": computed,
                              "seed": trial_seed(spec.seed, cls.name, obj.index, cond)})
    return tasks


def object_offset(basin: Basin, skill: str, hand: str, obj: SampledObject,
                  rng: np.random.Generator) -> tuple[dict | None, list[float] | None]:
    """The object's computed basin (basin_rules; None for a static one) and its offset (None:
    the computed basin is empty)."""
    if basin.rule is None:
        return None, draw_offset(basin, rng, obj.yaw_rad)
    ob = basin_rules.object_basin(basin, skill, hand, obj)
    return ob.to_dict(), basin_rules.draw_edge_offset(ob, rng)


def execute_task(trial_fn: str | None, task: dict) -> dict:
    """Run one trial (in a worker process) and add the benchmark's bookkeeping fields."""
    fn = sweep.resolve_trial_fn(trial_fn)
    t0 = time.perf_counter()
    result = fn(task["skill"], task["object"], hand=task["hand"],
                offset=tuple(task["offset"]), seed=task["seed"])
    record = json.loads(json.dumps(result))  # must be JSON-serialisable; copies it too
    record.update({k: task[k] for k in ("key", "skill", "object_index", "condition", "class",
                                        "basin", "object_info", "object_basin")})
    record["offset"] = list(task["offset"])
    record["wall_s"] = time.perf_counter() - t0
    record["worker"] = os.getpid()
    return record


# ----------------------------------------------------------------------------- statistics


def rate(trials: list[dict]) -> dict:
    n = len(trials)
    k = sum(bool(t["success"]) for t in trials)
    ci = wilson_interval(k, n)
    failures: dict[str, int] = {}
    for t in trials:
        if not t["success"]:
            failures[t.get("outcome", "?")] = failures.get(t.get("outcome", "?"), 0) + 1
    return {"n": n, "successes": k, "rate": k / n if n else None,
            "wilson95": list(ci) if ci else None,
            "failures": dict(sorted(failures.items(), key=lambda kv: (-kv[1], kv[0])))}


def worst_objects(trials: list[dict], k: int = N_WORST) -> list[dict]:
    """Objects that failed in the most conditions (ties: lower index first)."""
    by_obj: dict[int, list[dict]] = {}
    for t in trials:
        by_obj.setdefault(t["object_index"], []).append(t)
    rows = []
    for index, ts in by_obj.items():
        failed = [t for t in ts if not t["success"]]
        if failed:
            rows.append({"object_index": index,
                         "object": ts[0]["object_info"]["description"],
                         "failed": len(failed), "of": len(ts),
                         "outcomes": {t["condition"]: t.get("outcome", "?") for t in ts},
                         "reason": failed[0].get("reason", "")})
    rows.sort(key=lambda r: (-r["failed"], r["object_index"]))
    return rows[:k]


def object_basins(trials: list[dict]) -> list[dict]:
    """Per object: its computed basin (mm) and the offset tried (None: empty basin)."""
    offsets = {t["object_index"]: t["offset"] for t in trials if t["condition"] == "offset"}
    rows = []
    for t in sorted((t for t in trials if t["condition"] == "nominal"),
                    key=lambda t: t["object_index"]):
        ob = t.get("object_basin")
        if not ob:
            continue
        rows.append({"object_index": t["object_index"],
                     "object": t["object_info"]["description"], "rule": ob["rule"],
                     "u_mm": [round(v * 1e3, 1) for v in ob["u"]],
                     "v_mm": [round(v * 1e3, 1) for v in ob["v"]],
                     "nominal_inside": ob.get("nominal_inside", True),
                     "nominal_success": bool(t["success"]),
                     "offset_mm": (None if t["object_index"] not in offsets else
                                   [round(v * 1e3, 1) for v in offsets[t["object_index"]][:2]]),
                     "derivation": ob["derivation"]})
    return rows


def skill_summary(trials: list[dict]) -> dict:
    out = {cond: rate([t for t in trials if t["condition"] == cond]) for cond in CONDITIONS}
    out["object_basins"] = object_basins(trials)
    out["empty_basin"] = sum(r["offset_mm"] is None for r in out["object_basins"])
    out["all"] = rate(trials)
    kinds: dict[str, list[dict]] = {}
    for t in trials:
        kinds.setdefault(t["object_info"]["kind"].split(":")[0], []).append(t)
    out["by_shape"] = {k: rate(v) for k, v in sorted(kinds.items())}
    out["worst_objects"] = worst_objects(trials)
    out["warnings"] = warning_summary(trials)
    return out


def warning_summary(trials: list[dict]) -> dict:
    """How many trials logged a warning, and which causes any trial printed more than once
    (issue 18: at most once per skill run per cause); trials without a count are not judged."""
    counted = [t["warnings"] for t in trials if t.get("warnings") is not None]
    causes: Counter[str] = Counter()
    for w in counted:
        causes.update(r["message"] for r in w["repeated"])
    return {"counted": len(counted), "warned": sum(w["total"] > 0 for w in counted),
            "repeated": sum(bool(w["repeated"]) for w in counted),
            "repeated_causes": dict(causes.most_common())}


def shares_trials(a: str, b: str, catalog: ClassCatalog) -> bool:
    """Same class and basin: make_tasks gives both the same objects, offsets and seeds."""
    sa, sb = catalog.skills[a], catalog.skills[b]
    return sa.object_class == sb.object_class and sa.basin == sb.basin


def comparison_pairs(skills: tuple[str, ...], catalog: ClassCatalog
                     ) -> list[tuple[str, str, str | None]]:
    """(a, b, thesis) to compare: the thesis' pairs of COMPARISONS whose skills both ran (a =
    the one the thesis says is better), then every other pair of run skills sharing class and
    basin, in run order, without a thesis claim (None)."""
    run = [s for s in skills if s in catalog.skills]
    out = [(a, b, why) for a, b, why in COMPARISONS if a in run and b in run]
    listed = {frozenset((a, b)) for a, b, _ in out}
    for i, a in enumerate(run):
        for b in run[i + 1:]:
            if frozenset((a, b)) not in listed and shares_trials(a, b, catalog):
                out.append((a, b, None))
    return out


def compare(a: str, b: str, why: str | None, by_skill: dict[str, list[dict]],
            catalog: ClassCatalog) -> dict | None:
    """Paired comparison of skill a vs b (same objects, offsets, seeds), per condition: the
    success rates and McNemar (the fields bench_generality reads) and every measure of
    grasp_nodes.experiments.paired with its verdict (why None: no thesis claim; at the
    nominal pose the thesis claims nothing either, a control)."""
    if a not in by_skill or b not in by_skill:
        return None
    out = {"a": a, "b": b, "thesis": why, "paired": shares_trials(a, b, catalog)}
    for cond in CONDITIONS:
        ta = {t["object_index"]: t for t in by_skill[a] if t["condition"] == cond}
        tb = {t["object_index"]: t for t in by_skill[b] if t["condition"] == cond}
        common = sorted(set(ta) & set(tb))
        measures = paired.compare_measures([(ta[i], tb[i]) for i in common])
        claimed = CLAIMED_MEASURES.get((a, b), ()) if why is not None else ()
        for m in measures.values():  # the thesis' claim is about offsets (COMPARISONS)
            m["verdict"] = paired.measure_verdict(
                m, thesis=cond == "offset" and m["measure"] in claimed, a=a, b=b)
        ok = measures["success"]
        out[cond] = {"n": len(common), "rate_a": ok["rate_a"], "rate_b": ok["rate_b"],
                     "wilson95_a": ok["wilson95_a"], "wilson95_b": ok["wilson95_b"],
                     "only_a": ok["only_a"], "only_b": ok["only_b"], "mcnemar_p": ok["p"],
                     "a_beats_b": bool(ok["a_better"]), "measures": measures,
                     "verdict": ok["verdict"]}
    return out


def verdict(o: dict, alpha: float = 0.05) -> str:
    """The thesis' direction (a beats b) on paired trials: it holds only with the sign and
    McNemar p < alpha; the right sign alone is not a result at this n."""
    return paired.measure_verdict({"n": o.get("n", 1), "p": o["mcnemar_p"],
                                   "a_better": bool(o["a_beats_b"])}, thesis=True, alpha=alpha)


def summarize(spec: GeneralitySpec, catalog: ClassCatalog, trials: list[dict]) -> dict:
    by_skill: dict[str, list[dict]] = {}
    for t in trials:
        by_skill.setdefault(t["skill"], []).append(t)
    skills = {}
    for skill in spec.skills:
        cls, basin = catalog.for_skill(skill), catalog.basin_for_skill(skill)
        skills[skill] = {"class": cls.name, "class_description": cls.describe(),
                         "hand": cls.hand, "basin": basin.name,
                         "basin_m": {"frame": basin.frame, "shape": basin.shape,
                                     "x": list(basin.x), "y": list(basin.y),
                                     "yaw": list(basin.yaw), "source": basin.source,
                                     "rule": basin.rule},
                         **skill_summary(by_skill.get(skill, []))}
    comparisons = [c for c in (compare(a, b, why, by_skill, catalog)
                               for a, b, why in comparison_pairs(spec.skills, catalog))
                   if c is not None]
    return {"skills": skills, "comparisons": comparisons}


# ----------------------------------------------------------------------------- files


def prepare_out_dir(out: Path, spec: GeneralitySpec) -> None:
    """Create DIR, or reuse it for a run with the same seed, class file and trial function."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / SPEC_FILE
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except ValueError:
            old = None
        if not old or old.get("fingerprint") != spec.fingerprint():
            raise GeneralityError(f"{out} holds a different generality run ({SPEC_FILE}: "
                                  "other seed, class file or trial function); use another --out")
        return
    if (out / sweep.TRIALS_FILE).exists():
        raise GeneralityError(f"{out} has {sweep.TRIALS_FILE} but no {SPEC_FILE}; "
                              "use another --out")
    sweep.write_atomic(path, json.dumps({"fingerprint": spec.fingerprint(),
                                         "run": spec.run_identity()}, indent=1))


def trials_csv(trials: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for t in trials:
        dx, dy, dyaw = t["offset"]
        w.writerow([t["key"], t["skill"], t["object_index"], t["condition"],
                    t["object_info"]["kind"], dx, dy, dyaw, t.get("seed", ""),
                    int(bool(t["success"])), t.get("outcome", ""), t.get("reason", ""),
                    t["object_info"]["description"], _csv_value(primary_success(t)),
                    _csv_value(t.get(paired.DISPLACEMENT_KEY))])
    return buf.getvalue()


def _csv_value(v) -> str | int | float:
    """Empty for a measure the record lacks; 0/1 for a flag."""
    return "" if v is None else int(v) if isinstance(v, bool) else v


def _pct(r: dict) -> str:
    if not r["n"]:
        return "n/a"
    lo, hi = r["wilson95"]
    return f"{r['successes']}/{r['n']} {r['rate']:.0%} [{lo:.0%}-{hi:.0%}]"


def summary_lines(results: dict) -> list[str]:
    """One line per skill and per comparison (the CLI output; summary.md)."""
    lines = []
    for skill, s in results["summary"]["skills"].items():
        fails = ", ".join(f"{k} {v}" for k, v in s["all"]["failures"].items()) or "none"
        lines.append(f"{skill} ({s['class']}): nominal {_pct(s['nominal'])}, offset "
                     f"{_pct(s['offset'])}; failures: {fails}")
    for c in results["summary"]["comparisons"]:
        for cond, where in (("offset", "at offsets"), ("nominal", "at the nominal pose")):
            o = c[cond]
            if not o["n"]:
                continue
            for m in o["measures"].values():
                lines.append(f"{c['a']} vs {c['b']} {where}, "
                             f"{paired.measure_text(m, c['a'], c['b'])}: {m['verdict']}")
    return lines


def warning_lines(results: dict) -> list[str]:
    """One line per skill: trials that logged warnings, and repeats of one cause in a trial."""
    lines = []
    for skill, s in results["summary"]["skills"].items():
        w = s.get("warnings") or {}
        if not w.get("counted"):
            continue
        causes = "; ".join(f"{m!r} in {n}" for m, n in w["repeated_causes"].items())
        lines.append(f"- {skill}: warnings in {w['warned']} of {w['counted']} trials; a cause "
                     f"printed twice in one trial: {w['repeated']}"
                     + (f" ({causes})" if causes else ""))
    return lines


def summary_markdown(results: dict) -> str:
    spec = results["generality"]
    lines = [f"# grasp generality (n = {spec['n']} objects per skill, seed {spec['seed']})", "",
             "| skill | class | nominal (95 % Wilson) | offset in basin (95 % Wilson) | "
             "failures by outcome |", "|---|---|---|---|---|"]
    for skill, s in results["summary"]["skills"].items():
        fails = ", ".join(f"{k} {v}" for k, v in s["all"]["failures"].items()) or "none"
        lines.append(f"| {skill} | {s['class']} | {_pct(s['nominal'])} | {_pct(s['offset'])} "
                     f"| {fails} |")
    lines += ["", *[f"- {line}" for line in summary_lines(results)[len(
        results["summary"]["skills"]):]], *warning_lines(results), "", "## Worst objects", ""]
    for skill, s in results["summary"]["skills"].items():
        for w in s["worst_objects"]:
            lines.append(f"- {skill} #{w['object_index']} {w['object']}: failed {w['failed']}"
                         f"/{w['of']} ({', '.join(f'{k} {v}' for k, v in w['outcomes'].items())})"
                         f" - {w['reason']}")
    lines += ["", "## Offset basins", ""]
    for skill, s in results["summary"]["skills"].items():
        b = s["basin_m"]
        if b.get("rule") in (None, "measured"):
            lines.append(f"- {skill}: {b['shape']} x {b['x']} m, y {b['y']} m, yaw {b['yaw']} "
                         f"rad ({b['frame']} frame{', outer band' if b.get('rule') else ''}): "
                         f"{b['source']}")
        else:
            lines.append(f"- {skill}: rule {b['rule']}, per object (u along the closing "
                         f"fingers, v across; offsets in the outer band "
                         f"{basin_rules.EDGE_BAND} of one half-axis): {b['source']}; "
                         f"{s.get('empty_basin', 0)} object(s) with an empty basin (no offset "
                         "trial)")
    for skill, s in results["summary"]["skills"].items():
        rows = s.get("object_basins") or []
        if not rows:
            continue
        lines += ["", f"### {skill}: computed basins", "",
                  "| # | object | u mm | v mm | offset tried (world x, y mm) | nominal |",
                  "|---|---|---|---|---|---|"]
        for r in rows:
            off = f"{r['offset_mm']}" if r["offset_mm"] is not None else (
                "empty basin" if r["nominal_inside"] else "empty: nominal outside the rule")
            lines.append(f"| {r['object_index']} | {r['object']} | {r['u_mm']} | {r['v_mm']} "
                         f"| {off} | {'held' if r['nominal_success'] else 'failed'} |")
    return "\n".join(lines) + "\n"


def _write_results(out: Path, spec: GeneralitySpec, catalog: ClassCatalog,
                   trials: list[dict], plot: bool) -> dict:
    results = {"generality": spec.to_dict(), "fingerprint": spec.fingerprint(),
               "summary": summarize(spec, catalog, trials), "trials": trials}
    if plot:
        # matplotlib only when a plot is asked (~2.5 s)
        from grasp_nodes.experiments.generality_plot import plot_generality

        tmp = out / f".{PLOT_FILE}.tmp{os.getpid()}.png"
        plot_generality(results, tmp)
        os.replace(tmp, out / PLOT_FILE)
    sweep.write_atomic(out / sweep.CSV_FILE, trials_csv(trials))
    sweep.write_atomic(out / SUMMARY_FILE, summary_markdown(results))
    sweep.write_atomic(out / sweep.RESULTS_FILE, json.dumps(results, indent=1))
    return results


def comparable(results: dict) -> dict:
    """results without what depends on the machine or the output path (wall time, worker
    pid, the cache paths inside object specs): equal for the same command."""
    def clean(t: dict) -> dict:
        t = {k: v for k, v in t.items() if k not in (*sweep.WALL_CLOCK_KEYS, "object")}
        t["object_info"] = {k: v for k, v in t["object_info"].items() if k != "spec"}
        return t

    return {"generality": results["generality"], "summary": results["summary"],
            "trials": [clean(t) for t in results["trials"]]}


# ----------------------------------------------------------------------------- driver


@dataclass
class GeneralityOutcome:
    out_dir: Path
    results: dict
    ran: int
    resumed: int


def run_generality(spec: GeneralitySpec, out_dir: str | os.PathLike, workers: int = 1,
                   executor: str = "local", scheduler: str | None = None,
                   progress: bool = True, client=None, plot: bool = True,
                   start_method: str = "spawn") -> GeneralityOutcome:
    """Run (or resume) the benchmark into out_dir; see the module docstring for the files."""
    catalog = validate_spec(spec)
    sweep.resolve_trial_fn(spec.trial_fn)  # unloadable: fails before anything is written
    pool = sweep.make_executor(executor, workers, scheduler, client, start_method,
                               preload=sweep.DEFAULT_TRIAL_PRELOAD if spec.trial_fn is None
                               else ())
    out = Path(out_dir)
    try:
        prepare_out_dir(out, spec)
        tasks = make_tasks(spec, catalog, out / OBJECTS_DIR)
        log_path = out / sweep.TRIALS_FILE
        finished = {r["key"]: r for r in _load_finished(log_path)}
        todo = [t for t in tasks if t["key"] not in finished]
        running, pool = pool, None  # _run_tasks closes it
        errors = _run_tasks(running, spec, todo, finished, log_path, len(tasks), progress)
        if errors:
            raise GeneralityError(
                f"{len(errors)} of {len(todo)} trials raised (first: {errors[0]}); the finished "
                f"ones are saved in {log_path}; re-run the same command to retry the rest")
        trials = [finished[t["key"]] for t in tasks]
        results = _write_results(out, spec, catalog, trials, plot)
        return GeneralityOutcome(out, results, ran=len(todo), resumed=len(tasks) - len(todo))
    finally:
        if pool is not None:
            pool.close(cancel=True)


def _load_finished(path: Path) -> list[dict]:
    """Finished trial records from trials.jsonl (sweep.load_finished keys them by trial_id)."""
    if not path.exists():
        return []
    out, torn = [], False
    for line in path.read_text().splitlines():
        try:
            record = json.loads(line)
            if isinstance(record, dict) and "key" in record:
                out.append(record)
                continue
        except ValueError:
            pass
        torn = True
    if torn:  # a trial killed mid-write: rewrite without the torn line so appends stay clean
        sweep.write_atomic(path, "".join(json.dumps(r) + "\n" for r in out))
    return out


def _run_tasks(pool, spec: GeneralitySpec, todo: list[dict], finished: dict, log_path: Path,
               total: int, progress: bool) -> list[str]:
    errors: list[str] = []
    log = sweep.TrialLog(log_path)
    bar = _progress(total, len(finished), progress)
    n_ok = sum(bool(r["success"]) for r in finished.values())
    clean = False
    try:
        for args, record, exc in pool.run(execute_task, [(spec.trial_fn, t) for t in todo]):
            task = args[1]
            if exc is not None:
                errors.append(f"{task['key']} ({task['object_info']['description']}): "
                              f"{type(exc).__name__}: {exc}")
                continue
            log.append(record)
            finished[record["key"]] = record
            n_ok += bool(record["success"])
            bar.set_postfix(success=f"{n_ok}/{len(finished)}", refresh=False)
            bar.update(1)
        clean = True
    finally:
        bar.close()
        log.close()
        pool.close(cancel=not clean)
    return errors


def _progress(total: int, initial: int, enabled: bool):
    from tqdm import tqdm  # progress bar only when shown

    return tqdm(total=total, initial=initial, unit="trial", file=sys.stderr,
                disable=not enabled, dynamic_ncols=True, desc="generality")


def load_results(path: str | os.PathLike) -> dict:
    return sweep.load_results(path)


__all__ = ["COMPARISONS", "CONDITIONS", "GeneralityError", "GeneralityOutcome",
           "GeneralitySpec", "comparable", "default_skills", "make_tasks", "run_generality",
           "summary_lines", "wilson_interval"]
