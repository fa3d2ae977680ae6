"""The search: Optuna's ask-and-tell over the problem's parameters, in deterministic batches.

Why ask-and-tell: the trials are not run by Optuna (``study.optimize`` would
call one Python function per trial in this process); they are batches of
study tasks through the executor (local processes, Dask, SLURM) and the
result store. Asking ``parallel`` trials, evaluating them together (their
fields in one stage, their layouts in another) and telling the results is
exactly the loop the executor wants, and keeps Optuna out of the workers.

Determinism and resume
    * Optuna's storage is a journal file in the output folder
      (``optuna.journal``): every ask, parameter and tell is appended as it
      happens. After ``kill -9`` the same command loads it and goes on.
    * Trials come in batches of ``parallel`` by trial number (0..p-1, p..2p-1,
      ...). A batch is asked completely, evaluated, then told in trial order.
    * The sampler is created afresh for every ask, seeded with
      ``seed * 1_000_003 + trial number``: what it proposes depends only on the
      trials in the storage and that seed, never on how many asks a process
      made before. So a resumed run asks what the uninterrupted one asked.
    * Trials a killed run left running (asked, maybe evaluated, not told) are
      evaluated again (their fields and layouts come from the store) and told.
    * A trial a kill caught while it was being asked (created, its parameters
      not yet sampled: sampling is the slow part of an ask) gets them now,
      from a sampler seeded the same way, on the same history.
    The one case this cannot repeat is a kill in the microseconds between the
    writes of two parameters of one trial, before Optuna's startup trials.

The lopsided cost
    A finger parameter needs new fields (seconds to minutes); a layout
    parameter needs a superposition and a region (tens of ms). With
    ``layout_search = "inner"`` (and both kinds of parameters) the outer
    search proposes finger designs only, and each finger design gets its own
    layout search: ``inner_trials`` layouts, asked from an in-memory Optuna
    study (same sampler kind, seeded from the outer trial), in rounds of
    :data:`INNER_ROUND` layouts through the executor. The outer trial's value
    is its best layout's; the layout is kept with the trial. With
    ``"joint"`` all parameters are searched together.

Infeasible designs (constraints, or an invalid design) are told as failed
trials, with the reason in the trial's user attributes: never a value, never
the best.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import time
from pathlib import Path
from typing import Any, Callable

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.optimize.constraints import design_violations, layout_violations
from handeval.optimize.evaluate import Evaluator
from handeval.optimize.problem import OptimizationProblem, design_with, values_of

JOURNAL = "optuna.journal"
SEED_STRIDE = 1_000_003
# Layouts of one inner search evaluated per executor stage.
INNER_ROUND = 8
RANDOM_SUFFIX = "-random"


@dataclasses.dataclass
class TrialRecord:
    """One finished trial, as the outputs use it.

    Attributes
    ----------
    number : int
    params : dict of path to SI value (every searched parameter, layout ones included)
    value : float
        The objective (NaN when infeasible or failed).
    feasible : bool
    reason : str
        Why it is infeasible or failed ("" otherwise).
    volumes : dict of radius (m) to volume (m^3)
    batch : int
    batch_s : float
        Wall time of its batch's evaluation, s.
    layouts : int
        Layout evaluations it took (1 in a joint search, the inner trials otherwise).
    """

    number: int
    params: dict[str, Any]
    value: float
    feasible: bool
    reason: str
    volumes: dict[float, float]
    batch: int
    batch_s: float
    layouts: int


@dataclasses.dataclass
class SearchResult:
    """A finished search (one study in the journal)."""

    name: str
    sampler: str
    trials: list[TrialRecord]
    reference: dict[float, float]
    field_summaries: list[dict[str, Any]]

    @property
    def best(self) -> TrialRecord | None:
        """The feasible trial with the largest value (the lowest number on ties); None if none."""
        feasible = [t for t in self.trials if t.feasible and math.isfinite(t.value)]
        return max(feasible, key=lambda t: (t.value, -t.number)) if feasible else None

    def best_so_far(self) -> list[float]:
        """The best feasible value after each trial (NaN before the first feasible one)."""
        out, best = [], math.nan
        for t in self.trials:
            if t.feasible and math.isfinite(t.value) and not (t.value <= best):
                best = t.value
            out.append(best)
        return out

    def wall_times(self) -> list[float]:
        """Cumulative evaluation wall time at each trial's tell, s (a batch's time counted once)."""
        out, total, seen = [], 0.0, set()
        for t in self.trials:
            if t.batch not in seen:
                seen.add(t.batch)
                total += t.batch_s
            out.append(total)
        return out


def problem_fingerprint(problem: OptimizationProblem) -> str:
    """What a journal's trials depend on (everything but the trial count), as a short hash."""
    search = dataclasses.replace(problem.search, trials=0, confirm_top=0, confirm_resolution=problem.search.resolution,
                                 direct_test=False, whole_hand=False)
    parts: tuple[Any, ...] = (problem.design.to_toml(), problem.parameters, problem.objective, problem.constraints, search)
    if any(p.step is not None for p in problem.parameters):
        # stepped ranges are sampled as step indices (SearchParameter.distribution); a journal of the earlier
        # stepped floats cannot be continued with them
        parts += ("stepped ranges as indices",)
    text = repr(parts)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def make_sampler(kind: str, seed: int) -> Any:
    """An Optuna sampler of ``kind`` ("tpe", "cmaes", "random") with ``seed``."""
    import optuna

    if kind == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True)
    if kind == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    if kind == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    raise DesignError("search.sampler", kind, "one of tpe, cmaes, random")


def trial_seed(seed: int, number: int) -> int:
    return (seed * SEED_STRIDE + number) % (2**31 - 1)


def open_journal(out_dir: Path) -> Any:
    """The Optuna storage in ``out_dir`` (a journal file, appended to)."""
    import optuna
    from optuna.storages.journal import JournalFileBackend

    out_dir.mkdir(parents=True, exist_ok=True)
    return optuna.storages.JournalStorage(JournalFileBackend(str(out_dir / JOURNAL)))


def sphere_volumes(radii: tuple[float, ...]) -> dict[float, float]:
    """Each sphere's own volume, m^3, by radius (m)."""
    return {r: 4.0 / 3.0 * math.pi * r**3 for r in radii}


def reference_volumes(problem: OptimizationProblem, evaluator: Evaluator) -> dict[float, float]:
    """The volume each radius is divided by (``objective.normalise``), m^3.

    "object" (the default): the sphere's own volume, defined for every design.
    "base": the base design's volume at the evaluator's resolution, for every
    radius; if that is 0 (or failed) for any radius, the ratio is undefined
    there, and every radius takes the sphere's volume instead (one scale for
    all, not a mix of the two: a mix weights the radii by an accident of the
    reference). :func:`normalisation_used` says which one applied.
    """
    radii = problem.objective.radii
    sphere = sphere_volumes(radii)
    if problem.objective.normalise == "object":
        return sphere
    base = evaluator.evaluate([problem.design], stage="reference layouts")[0] or {}
    return {r: base[r] for r in radii} if all(base.get(r, 0.0) > 0 for r in radii) else sphere


def normalisation_used(problem: OptimizationProblem, reference: dict[float, float]) -> str:
    """ "base" or "object": what :func:`reference_volumes` returned ``reference`` as."""
    return "object" if reference == sphere_volumes(problem.objective.radii) else "base"


def objective_value(problem: OptimizationProblem, volumes: dict[float, float], reference: dict[float, float]) -> float:
    return problem.objective.value({r: volumes[r] / reference[r] for r in problem.objective.radii})


class Search:
    """One search of ``problem`` (see the module docstring).

    Parameters
    ----------
    problem : OptimizationProblem
    out_dir : Path
        Where the journal lives.
    session : handeval.study.StudySession
    sampler : str or None
        Overrides ``problem.search.sampler`` (the random baseline).
    log : callable or None
        Gets one line per batch.
    """

    def __init__(self, problem: OptimizationProblem, out_dir: Path, session: Any, *, sampler: str | None = None,
                 log: Callable[[str], None] | None = None, evaluator: Evaluator | None = None):
        self.problem = problem
        self.out_dir = Path(out_dir)
        self.session = session
        self.sampler = sampler or problem.search.sampler
        self.name = problem.name + ("" if sampler is None or sampler == problem.search.sampler else RANDOM_SUFFIX)
        self.log = log or (lambda line: None)
        self.evaluator = evaluator or Evaluator(problem, problem.search.resolution, session)
        self.outer = problem.finger_parameters if problem.nested else problem.parameters
        self.reference: dict[float, float] = {}

    # -- the loop ------------------------------------------------------------

    def run(self) -> SearchResult:
        import optuna
        from optuna.trial import TrialState

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        storage = open_journal(self.out_dir)
        study = optuna.create_study(study_name=self.name, storage=storage, direction="maximize", load_if_exists=True,
                                    sampler=make_sampler(self.sampler, self.problem.search.seed))
        self.storage, self.study_id = storage, storage.get_study_id_from_name(self.name)
        fingerprint = problem_fingerprint(self.problem)
        stored = study.user_attrs.get("problem")
        if stored is None:
            study.set_user_attr("problem", fingerprint)
        elif stored != fingerprint:
            raise DesignError("-o", str(self.out_dir), "an output folder of this same optimisation "
                              "(its journal holds another problem; choose another folder or delete it)")
        self.reference = reference_volumes(self.problem, self.evaluator)
        distributions = {p.path: p.distribution() for p in self.outer}
        total, parallel = self.problem.search.trials, self.problem.search.parallel
        while True:
            trials = study.get_trials(deepcopy=False)
            unfinished = [t for t in trials if t.state == TrialState.RUNNING]
            start = unfinished[0].number if unfinished else len(trials)
            if start >= total:
                break
            end = min(total, (start // parallel + 1) * parallel)
            for trial in unfinished:
                if trial.number < end and set(trial.params) != set(distributions):
                    self.complete_ask(study, trial, distributions)
            while len(study.get_trials(deepcopy=False)) < end:
                number = len(study.get_trials(deepcopy=False))
                study.sampler = make_sampler(self.sampler, trial_seed(self.problem.search.seed, number))
                study.ask(distributions)
            batch = [t for t in study.get_trials(deepcopy=False) if start <= t.number < end]
            began = time.perf_counter()
            outcomes = self.evaluate_batch([values_of(self.outer, t.params) for t in batch], [t.number for t in batch])
            elapsed = time.perf_counter() - began
            for trial, (value, attrs) in zip(batch, outcomes):
                attrs = {**attrs, "batch": start // parallel, "batch_s": elapsed}
                trial_id = storage.get_trial_id_from_study_id_trial_number(self.study_id, trial.number)
                for key, item in attrs.items():
                    storage.set_trial_user_attr(trial_id, key, item)
                if value is None:
                    study.tell(trial.number, state=TrialState.FAIL)
                else:
                    study.tell(trial.number, value)
            best = max((v for v, _ in outcomes if v is not None), default=math.nan)
            self.log(f"handeval: {self.name}: trials {start}-{end - 1} of {total} in {elapsed:.1f} s, "
                     f"best of batch {best:.4g}")
        return self.result(study)

    def complete_ask(self, study: Any, frozen: Any, distributions: dict[str, Any]) -> None:
        """Sample the parameters a killed run had not yet written for trial ``frozen`` (as its ask would have)."""
        import optuna

        study.sampler = make_sampler(self.sampler, trial_seed(self.problem.search.seed, frozen.number))
        trial_id = self.storage.get_trial_id_from_study_id_trial_number(self.study_id, frozen.number)
        trial = optuna.trial.Trial(study, trial_id)
        for path, distribution in distributions.items():
            suggest(trial, path, distribution)

    def result(self, study: Any) -> SearchResult:
        records = []
        for t in study.get_trials(deepcopy=False):
            if t.number >= self.problem.search.trials or not t.state.is_finished():
                continue
            attrs = t.user_attrs
            params = values_of(self.outer, t.params)
            params.update(attrs.get("layout", {}))
            records.append(TrialRecord(
                number=t.number, params=params, value=float(t.value) if t.value is not None else math.nan,
                feasible=t.value is not None, reason=attrs.get("reason", ""),
                volumes={float(r): v for r, v in attrs.get("volumes", {}).items()},
                batch=int(attrs.get("batch", -1)), batch_s=float(attrs.get("batch_s", 0.0)),
                layouts=int(attrs.get("layouts", 0)),
            ))
        return SearchResult(self.name, self.sampler, records, self.reference, self.evaluator.field_summaries)

    # -- one batch -----------------------------------------------------------

    def design_of(self, params: dict[str, Any], number: int) -> HandDesign:
        return design_with(self.problem.design, params, name=f"{self.problem.name}_trial{number}")

    def evaluate_batch(self, params: list[dict[str, Any]], numbers: list[int]) -> list[tuple[float | None, dict[str, Any]]]:
        """(value or None, user attributes) per trial."""
        outcomes: list[tuple[float | None, dict[str, Any]] | None] = [None] * len(params)
        designs: dict[int, HandDesign] = {}
        for k, (values, number) in enumerate(zip(params, numbers)):
            try:
                design = self.design_of(values, number)
                reasons = design_violations(design, self.problem.constraints)
                if not reasons and not self.problem.nested:
                    reasons = layout_violations(design, self.problem.constraints)
            except DesignError as error:
                reasons = [f"invalid design: {error}"]
            if reasons:
                outcomes[k] = (None, {"reason": "; ".join(reasons), "layouts": 0})
            else:
                designs[k] = design
        if designs:
            order = sorted(designs)
            if self.problem.nested:
                results = self.inner_searches([designs[k] for k in order], [numbers[k] for k in order])
            else:
                volumes = self.evaluator.evaluate([designs[k] for k in order])
                results = [self.scored(v, {"layouts": 1}) for v in volumes]
            for k, outcome in zip(order, results):
                outcomes[k] = outcome
        return [o for o in outcomes if o is not None]

    def scored(self, volumes: dict[float, float] | None, attrs: dict[str, Any]) -> tuple[float | None, dict[str, Any]]:
        if volumes is None:
            return None, {**attrs, "reason": "evaluation failed (a layout task raised; see the store's failures)"}
        value = objective_value(self.problem, volumes, self.reference)
        return value, {**attrs, "volumes": {repr(r): v for r, v in volumes.items()}}

    def inner_searches(self, fingers: list[HandDesign], numbers: list[int]) -> list[tuple[float | None, dict[str, Any]]]:
        """The best layout of each finger design (an inner search each, rounds through the executor together)."""
        import optuna

        layout = self.problem.layout_parameters
        distributions = {p.path: p.distribution() for p in layout}
        field_keys = self.evaluator.load_fields(fingers)
        studies = [optuna.create_study(direction="maximize") for _ in fingers]
        best: list[tuple[float, dict[str, float], dict[float, float]] | None] = [None] * len(fingers)
        infeasible = [0] * len(fingers)
        inner = self.problem.search.inner_trials
        for first in range(0, inner, INNER_ROUND):
            jobs: list[tuple[int, Any, HandDesign]] = []
            for f, (finger, study) in enumerate(zip(fingers, studies)):
                for number in range(first, min(inner, first + INNER_ROUND)):
                    study.sampler = make_sampler(self.sampler, trial_seed(trial_seed(self.problem.search.seed, numbers[f]), number))
                    trial = study.ask(distributions)
                    try:
                        design = design_with(finger, values_of(layout, trial.params))
                        reasons = layout_violations(design, self.problem.constraints)
                    except DesignError as error:
                        reasons = [str(error)]
                    if reasons:
                        study.tell(trial, state=optuna.trial.TrialState.FAIL)
                        infeasible[f] += 1
                    else:
                        jobs.append((f, trial, design))
            volumes = self.evaluator.volumes([d for _, _, d in jobs], [field_keys[f] for f, _, _ in jobs],
                                             stage="inner layouts")
            for (f, trial, _), vol in zip(jobs, volumes):
                if vol is None:
                    studies[f].tell(trial, state=optuna.trial.TrialState.FAIL)
                    continue
                value = objective_value(self.problem, vol, self.reference)
                studies[f].tell(trial, value)
                current = best[f]
                if current is None or value > current[0]:
                    best[f] = (value, values_of(layout, trial.params), vol)
        out: list[tuple[float | None, dict[str, Any]]] = []
        for f in range(len(fingers)):
            attrs: dict[str, Any] = {"layouts": inner, "layouts_infeasible": infeasible[f]}
            entry = best[f]
            if entry is None:
                out.append((None, {**attrs, "reason": "no feasible layout found by the inner search"}))
                continue
            value, params, vol = entry
            out.append((value, {**attrs, "layout": params, "volumes": {repr(r): v for r, v in vol.items()}}))
        return out


def suggest(trial: Any, name: str, distribution: Any) -> Any:
    """``trial``'s value of ``name`` from ``distribution`` (Optuna's public suggest API)."""
    import optuna

    if isinstance(distribution, optuna.distributions.CategoricalDistribution):
        return trial.suggest_categorical(name, distribution.choices)
    if isinstance(distribution, optuna.distributions.IntDistribution):
        return trial.suggest_int(name, distribution.low, distribution.high)
    return trial.suggest_float(name, distribution.low, distribution.high, step=distribution.step)


def run_search(problem: OptimizationProblem, out_dir: str | Path, session: Any, *, sampler: str | None = None,
               log: Callable[[str], None] | None = None, evaluator: Evaluator | None = None) -> SearchResult:
    """Run (or resume) the search of ``problem`` with its journal in ``out_dir``; see :class:`Search`."""
    return Search(problem, Path(out_dir), session, sampler=sampler, log=log, evaluator=evaluator).run()

