"""Scene theories: the three Dempster–Shafer fusion stages and the search for the best theory (ignorance paper §4.3–4.5).

A *scene theory* classifies every scene segment: each segment is explained by one object
hypothesis or by the null hypothesis (unknown object).  Its quality is the mass ``m(h)`` that
three fusion stages give it (Fig. 2):

1. **Metric stage** (:func:`metric_mass`): the masses of all parts of one object hypothesis,
   present (eq. 12–16) and absent (eq. 17–19, :mod:`mvrec.fusion.part_masses`), each weighted by
   eq. 20 — the part's *positive* weight if it was found, its *negative* weight if not — and
   combined by Dempster's rule (eq. 6).  Contradictory categorical part evidence (a total
   conflict, e.g. a part certain to be there and another certain to be absent) makes the
   hypothesis rejected, ``m(h_n) = 1`` (mvrec's choice: the cheaper error, §5 E2).
2. **Semantic stage** (:func:`semantic_mass`): each object's metric mass combined with the fixed
   prior masses of the relations it has with the other objects *of the same theory*
   (:class:`Relation`, :attr:`SceneKnowledge.relation_priors`; relations :data:`RELATIONS`).  A
   prior ``m(h_n) = 1`` (an impossible relation such as "chair above monitor") forces
   ``m(h_n) = 1`` — also against a metric ``m(h) = 1``, where eq. 6 would be in total conflict:
   the categorical rule wins.
3. **Scene stage** (:func:`scene_mass`): every object's semantic mass, ``m(h)`` and ``m(h_n)``
   scaled by 0.1 (the rest to ignorance) unless ``m(h_n) = 1``, combined into the theory's mass.
   An object with ``m(h_n) = 1`` makes the theory's ``m(h) = 0``: the theory is *impossible*.

What the paper's fitness implies.  Adding an object of scaled mass (c, d, w) to a theory of
mass (a, b, u) gives ``m(h) = (a c + a w + u c) / (1 − a d − b c)``, which exceeds a exactly when
``c (1 − b) > a d``.  So in a theory with no support yet (a = 0) *any* object with m(h) > 0 raises
the fitness, however strong the evidence against it, and in a theory with support an object
lowers it only when its disbelief outweighs its belief by the factor ``(1 − b) / a`` — a mostly
denied object (c = 0.005, d = 0.09 next to a = 0.05) still raises m(h).  Hence the fitness alone
cannot leave a segment unknown if nothing competes with the objects: the *null hypotheses* must.

The null hypotheses (§4: "a null hypothesis (hypothesis of unknown object) is additionally
attached to each segment").  They are ordinary hypotheses here, with the model name ``unknown``
(:data:`mvrec.data.UNKNOWN`), the segments of the object they compete with (so the theory holds
either the object or its null) and, as parts, the null's masses on those segments
(:func:`mvrec.fusion.part_masses.null_part_mass`: eq. 13 and 16 with the null's strength q_0 and
the known parts as its alternatives).  A theory that leaves segments unknown then has a mass of
its own, and an object enters the theory only where its belief beats the null's — e.g. where
present-part ignorance (eq. 14–16) or absent-part disbelief (eq. 19) has lowered it.  The
caller builds them (:mod:`mvrec.pipelines.ignorance`); no relation rule mentions ``unknown``,
so the semantic stage leaves them unchanged.  Segments explained by no hypothesis contribute
nothing; the empty theory has the vacuous mass, ``m(h) = 0``.

Two further remedies, neither in the paper, are kept as options: :meth:`SceneTheory.accepted`
keeps only chosen objects whose own (semantic-stage) belief exceeds their disbelief, and
``SceneTheoryConfig(fitness="margin")`` searches for the theory maximising ``m(h) − m(h_n)``
(then an object with net negative evidence never helps).

A relation applies its prior to its *subject* only: ``Relation(i, "above", j)`` looks up the
rule ``(model_i, "above", model_j)`` and fuses that prior into object i.  Whoever detects
relations emits both directions when both objects should be affected ("monitor above table"
and "table below monitor").

Search (§4.4–4.5).  Genes are segments (:attr:`SceneTheory.assignment`: segment → hypothesis
index or −1 for unknown).  A theory is *consistent* when every chosen hypothesis holds all of its
segments and no segment is used twice; internally it is a boolean selection over hypotheses
whose chosen members have pairwise disjoint segments.  A *single-gene substitution* sets one
segment to another candidate: to hypothesis j (j then takes all its segments, and every chosen
hypothesis sharing one of them is dropped) or to unknown (the hypothesis holding it is dropped).
:func:`search_ga` is the genetic algorithm: a population of random consistent theories, uniform
crossover of segment genes (a child keeps a hypothesis only if it inherited all its segments
from parents that chose it), mutation by one random single-gene substitution, elitism, and
local optimisation of every individual by best-improvement single-gene substitutions until no
substitution improves it; fitness is the theory's m(h) (impossible theories rank below every
possible one).  All single-gene neighbours of the whole population are evaluated in one
vectorised batch (the closed form of :func:`mvrec.fusion.dempster_shafer.combine_binary_arrays`,
with products over the relation list), so 30 hypotheses over 20 segments take a few
milliseconds per generation.  :func:`search_brute_force` enumerates all consistent theories, for
small scenes and tests.  :func:`theory_mass` evaluates one theory with the scalar stage functions
(the reference the vectorised fitness is tested against).

The altitude bounds of known objects above the ground (§4, "boundaries for altitude") are not
applied here: a hypothesis outside them is not formed (:mod:`mvrec.pipelines.ignorance`).

Written by hand: the fusion stages are the paper's; no maintained library offers a genetic
search over set-packing assignments with this fitness (DEAP/pygad would add a dependency for a
loop of a few lines and could not batch the neighbourhood evaluation).

References
----------
Ignorance paper (``papers/ignorance_dempster_shafer_scene_understanding``) §4.3 eq. 20, §4.4
(fusion, Fig. 2, scaling factor 0.1, genetic algorithm), §4.5; DESIGN §4.4.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from mvrec._checks import as_rng, check_finite, check_transform, is_count, readonly
from mvrec._typing import BoolArray, FloatArray, IntArray, Transform
from mvrec.errors import ConfigError, InputError
from mvrec.fusion.dempster_shafer import (
    TOTAL_CONFLICT_MARGIN,
    BinaryCombination,
    BinaryMass,
    combine_binary_many,
    combine_weighted,
)
from mvrec.fusion.part_masses import (
    AbsentPart,
    PartMassConfig,
    PartTrack,
    PresentPart,
    absent_part_mass,
    present_part_mass,
)

__all__ = [
    "RELATIONS",
    "ObjectHypothesis",
    "PartMass",
    "PartWeight",
    "Relation",
    "SceneKnowledge",
    "SceneProblem",
    "SceneTheory",
    "SceneTheoryConfig",
    "TheoryMass",
    "metric_mass",
    "prepare_scene",
    "scene_mass",
    "search_brute_force",
    "search_ga",
    "semantic_mass",
    "theory_mass",
]

RELATIONS: tuple[str, ...] = ("above", "below", "beside")
"""The semantic relations of the paper (§4)."""

_CATEGORICAL = 1.0 - 1e-12
_REJECTED = BinaryMass(0.0, 1.0, 0.0)


def _whole(value: object) -> int | None:
    """``value`` as an int if it is an int, a numpy integer or an integral float; else None (bools too)."""
    return int(value) if is_count(value) else None  # type: ignore[call-overload]  # is_count: a real number


def _check_relation_name(name: object, where: str) -> str:
    if name not in RELATIONS:
        raise InputError(
            f"{where}: unknown relation {name!r}; the relations are {list(RELATIONS)} (§4). "
            "Map other relations onto these or extend RELATIONS"
        )
    return str(name)


@dataclass(frozen=True, slots=True, kw_only=True)
class PartWeight:
    """Human-provided importance of one model part (§4.3, eq. 20).

    Attributes
    ----------
    positive : float, default 1.0
        Weight w of eq. 20 when the part is found (≥ 0).
    negative : float, default 1.0
        Weight when it is not found (≥ 0).  E.g. a door's board: weak positive, strong negative.
    """

    positive: float = 1.0
    negative: float = 1.0

    def __post_init__(self) -> None:
        for name in ("positive", "negative"):
            v = check_finite(getattr(self, name), f"PartWeight.{name}")
            if v < 0:
                raise InputError(f"PartWeight.{name} must be ≥ 0 (eq. 20); got {v}")
            object.__setattr__(self, name, v)


@dataclass(frozen=True, slots=True, kw_only=True)
class PartMass:
    """One part's evidence, ready for the metric stage.

    Attributes
    ----------
    part : str
        Model part name.
    mass : BinaryMass
        Its (unweighted) mass: one view's (:func:`~mvrec.fusion.part_masses.present_part_mass`,
        :func:`~mvrec.fusion.part_masses.absent_part_mass`) or accumulated over views
        (:class:`~mvrec.fusion.part_masses.PartTrack`).
    found : bool
        Picks eq. 20's positive (True) or negative (False) weight.
    """

    part: str
    mass: BinaryMass
    found: bool

    def __post_init__(self) -> None:
        if not isinstance(self.part, str) or not self.part:
            raise InputError(f"PartMass.part must be a non-empty part name; got {self.part!r}")
        if not isinstance(self.mass, BinaryMass):
            raise InputError(f"PartMass.mass must be a BinaryMass; got {type(self.mass).__name__}")
        object.__setattr__(self, "found", bool(self.found))


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ObjectHypothesis:
    """An object hypothesis (the paper's *metahypothesis*): a model aligned to a group of segments.

    Attributes
    ----------
    model : str
        Model name.
    segments : frozenset of int
        Ids of the scene segments it explains (its genes; non-empty).  Two hypotheses sharing a
        segment exclude each other.
    parts : tuple of PartMass
        Evidence of every model part, found or not (each part once).
    T_world_obj : (4, 4) array, optional
        The alignment's pose, carried through for the output.
    label : str
        Free text for reports (e.g. the front end's hypothesis id).

    Use :meth:`from_evidence` to build one from one view's raw part evidence and
    :meth:`from_tracks` from accumulated part tracks.
    """

    model: str
    segments: frozenset[int]
    parts: tuple[PartMass, ...]
    T_world_obj: Transform | None = None
    label: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.model, str) or not self.model:
            raise InputError(f"ObjectHypothesis.model must be a non-empty model name; got {self.model!r}")
        raw = self.segments
        ids = (
            None
            if isinstance(raw, str | bytes) or not isinstance(raw, Iterable)
            else [_whole(s) for s in raw]
        )
        if ids is None or any(i is None for i in ids):
            raise InputError(
                f"ObjectHypothesis.segments must be int segment ids (an iterable of ints); got {raw!r}. "
                "Fractional ids, bools and strings are not rounded or parsed"
            )
        segs = frozenset(i for i in ids if i is not None)
        if not segs:
            raise InputError(
                f"ObjectHypothesis.segments of {self.model!r} is empty: a hypothesis must explain at least "
                "one segment, or it can never be part of a scene theory"
            )
        object.__setattr__(self, "segments", segs)
        parts = tuple(self.parts)
        for i, p in enumerate(parts):
            if not isinstance(p, PartMass):
                raise InputError(f"ObjectHypothesis.parts[{i}] must be a PartMass; got {type(p).__name__}")
        names = [p.part for p in parts]
        if len(set(names)) != len(names):
            raise InputError(f"ObjectHypothesis.parts of {self.model!r} lists a part twice: {names}")
        object.__setattr__(self, "parts", parts)
        if self.T_world_obj is not None:
            object.__setattr__(
                self, "T_world_obj", readonly(check_transform(self.T_world_obj, "T_world_obj"))
            )

    @classmethod
    def from_evidence(
        cls,
        model: str,
        present: Sequence[PresentPart],
        absent: Sequence[AbsentPart],
        *,
        config: PartMassConfig | None = None,
        segments: Iterable[int] | None = None,
        T_world_obj: Transform | None = None,
        label: str = "",
    ) -> ObjectHypothesis:
        """From one view's part evidence (eq. 12–19 with ``config``'s variant).

        ``segments`` defaults to the segments of the present parts.
        """
        cfg = PartMassConfig() if config is None else config
        parts = [PartMass(part=p.part, mass=present_part_mass(p, cfg), found=True) for p in present]
        parts += [PartMass(part=a.part, mass=absent_part_mass(a, cfg), found=False) for a in absent]
        segs = frozenset(p.segment for p in present) if segments is None else frozenset(segments)
        return cls(model=model, segments=segs, parts=tuple(parts), T_world_obj=T_world_obj, label=label)

    @classmethod
    def from_tracks(
        cls,
        model: str,
        tracks: Mapping[str, PartTrack],
        *,
        segments: Iterable[int],
        T_world_obj: Transform | None = None,
        label: str = "",
    ) -> ObjectHypothesis:
        """From accumulated part tracks (:func:`mvrec.fusion.part_masses.accumulate_parts`); found = ``track.found``."""
        parts = tuple(PartMass(part=name, mass=t.mass, found=t.found) for name, t in tracks.items())
        return cls(
            model=model, segments=frozenset(segments), parts=parts, T_world_obj=T_world_obj, label=label
        )


@dataclass(frozen=True, slots=True)
class Relation:
    """A detected semantic relation between two object hypotheses of the scene.

    Attributes
    ----------
    subject : int
        Index of the hypothesis whose mass the prior is fused into.
    relation : str
        One of :data:`RELATIONS`.
    object : int
        Index of the other hypothesis.  The relation counts only in theories holding both.
    """

    subject: int
    relation: str
    object: int

    def __post_init__(self) -> None:
        _check_relation_name(self.relation, "Relation.relation")
        for name in ("subject", "object"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or int(v) < 0:
                raise InputError(f"Relation.{name} must be a hypothesis index ≥ 0; got {v!r}")
            object.__setattr__(self, name, int(v))
        if self.subject == self.object:
            raise InputError(
                f"a relation links two different hypotheses; got {self.subject} {self.relation} itself"
            )


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SceneKnowledge:
    """The human-provided knowledge of §4 and §5: part weights and relation priors.

    Attributes
    ----------
    part_weights : mapping of (model, part) to PartWeight
        Missing entries weigh 1 both ways (eq. 20 leaves the mass unchanged).
    relation_priors : mapping of (subject model, relation, object model) to BinaryMass
        The fixed prior of each defined relation (paper: 21 of them): positive (``m(h) > 0,
        m(h_n) = 0``), negative (``m(h) = 0, m(h_n) > 0``) or categorical (``m(h_n) = 1``:
        impossible).  Relations without a rule have no effect.  Relation names must be in
        :data:`RELATIONS`.
    """

    part_weights: Mapping[tuple[str, str], PartWeight] = field(default_factory=dict)
    relation_priors: Mapping[tuple[str, str, str], BinaryMass] = field(default_factory=dict)

    def __post_init__(self) -> None:
        weights = dict(self.part_weights)
        for key, w in weights.items():
            if not (isinstance(key, tuple) and len(key) == 2 and all(isinstance(k, str) for k in key)):
                raise InputError(f"part_weights keys must be (model, part) name pairs; got {key!r}")
            if not isinstance(w, PartWeight):
                raise InputError(f"part_weights[{key!r}] must be a PartWeight; got {type(w).__name__}")
        priors = dict(self.relation_priors)
        for rule, m in priors.items():
            if not (isinstance(rule, tuple) and len(rule) == 3 and all(isinstance(k, str) for k in rule)):
                raise InputError(
                    f"relation_priors keys must be (subject model, relation, object model); got {rule!r}"
                )
            _check_relation_name(rule[1], f"relation_priors[{rule!r}]")
            if not isinstance(m, BinaryMass):
                raise InputError(f"relation_priors[{rule!r}] must be a BinaryMass; got {type(m).__name__}")
        object.__setattr__(self, "part_weights", weights)
        object.__setattr__(self, "relation_priors", priors)

    def weight(self, model: str, part: str) -> PartWeight:
        """The weights of one part (1, 1 if none are given)."""
        return self.part_weights.get((model, part), _UNIT_WEIGHT)

    def prior(self, subject_model: str, relation: str, object_model: str) -> BinaryMass | None:
        """The prior of a relation rule, or None if there is no rule."""
        _check_relation_name(relation, "relation")
        return self.relation_priors.get((subject_model, relation, object_model))


_UNIT_WEIGHT = PartWeight()


@dataclass(frozen=True, slots=True, kw_only=True)
class SceneTheoryConfig:
    """Parameters of the fusion stages and of the genetic search (units, defaults, sources).

    Attributes
    ----------
    scale : float, default 0.1
        Scene-stage scaling of each object's m(h) and m(h_n) unless m(h_n) = 1 (§4.4: 0.1).
    population : int, default 16
        Individuals (scene theories) of the genetic algorithm.  The paper gives no value.
    generations : int, default 30
        Maximum generations (the paper: "a fixed number", not given).
    patience : int, default 6
        Stop after this many generations without a better best theory (mvrec's addition; local
        search makes most runs converge in a few generations).
    elite : int, default 2
        Best individuals copied unchanged into the next generation.
    crossover_rate : float, default 0.9
        Probability that a child is a crossover of two parents rather than a copy of one.
    mutation_rate : float, default 0.5
        Probability that a child gets one random single-gene substitution.
    tournament : int, default 2
        Tournament size of parent selection.
    max_local_steps : int, default 100
        Bound on improving substitutions per local search (it converges much earlier).
    fitness : {"belief", "margin"}, default "belief"
        What the search maximises: the theory's ``m(h)`` (the paper, §4.4) or
        ``m(h) − m(h_n)`` (mvrec's alternative, module docstring).
    """

    scale: float = 0.1
    population: int = 16
    generations: int = 30
    patience: int = 6
    elite: int = 2
    crossover_rate: float = 0.9
    mutation_rate: float = 0.5
    tournament: int = 2
    max_local_steps: int = 100
    fitness: Literal["belief", "margin"] = "belief"

    def __post_init__(self) -> None:
        if self.fitness not in ("belief", "margin"):
            raise ConfigError(f"SceneTheoryConfig.fitness must be 'belief' or 'margin'; got {self.fitness!r}")
        s = check_finite(self.scale, "SceneTheoryConfig.scale")
        if not 0.0 < s <= 1.0:
            raise ConfigError(f"SceneTheoryConfig.scale must lie in (0, 1] (§4.4: 0.1); got {s}")
        for name, lo in (
            ("population", 2),
            ("generations", 0),
            ("patience", 1),
            ("elite", 0),
            ("tournament", 1),
            ("max_local_steps", 0),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
                raise ConfigError(f"SceneTheoryConfig.{name} must be an int ≥ {lo}; got {v!r}")
            object.__setattr__(self, name, int(v))
        if self.elite > self.population:
            raise ConfigError(
                f"SceneTheoryConfig.elite ({self.elite}) must not exceed population ({self.population})"
            )
        for name in ("crossover_rate", "mutation_rate"):
            v = check_finite(getattr(self, name), f"SceneTheoryConfig.{name}")
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"SceneTheoryConfig.{name} is a probability in [0, 1]; got {v}")


# --------------------------------------------------------------------------------------------
# The three stages, scalar (the reference)
# --------------------------------------------------------------------------------------------


def metric_mass(hypothesis: ObjectHypothesis, knowledge: SceneKnowledge | None = None) -> BinaryMass:
    """Stage 1: the object's mass from its weighted part masses (eq. 20, then eq. 6).

    Returns
    -------
    BinaryMass
        The combined mass; ``m(h_n) = 1`` (rejected) if the parts are in total conflict
        (module docstring).  A hypothesis without parts is vacuous.
    """
    kb = SceneKnowledge() if knowledge is None else knowledge
    weights = []
    for p in hypothesis.parts:
        w = kb.weight(hypothesis.model, p.part)
        weights.append(w.positive if p.found else w.negative)  # positive / negative weight, §4.3
    out = combine_weighted([p.mass for p in hypothesis.parts], weights)  # eq. 20, then eq. 6
    return out.mass if isinstance(out, BinaryCombination) else _REJECTED


def semantic_mass(metric: BinaryMass, priors: Sequence[BinaryMass]) -> BinaryMass:
    """Stage 2: an object's metric mass fused with the priors of its relations (eq. 6).

    A categorical prior ``m(h_n) = 1`` gives ``m(h_n) = 1`` even against a metric ``m(h) = 1``
    (total conflict: the rule wins).
    """
    out = combine_binary_many([metric, *priors])
    if isinstance(out, BinaryCombination):
        return out.mass
    return _REJECTED


def scene_mass(object_masses: Sequence[BinaryMass], *, scale: float = 0.1) -> BinaryMass:
    """Stage 3: the theory's mass from its objects' semantic masses (§4.4).

    Each object's m(h) and m(h_n) are scaled by ``scale`` unless ``m(h_n) = 1``; then all are
    combined by Dempster's rule.  No theory of an empty scene: no objects gives the vacuous
    mass.  A rejected object makes ``m(h_n) = 1``.
    """
    scaled = [m if m.is_rejection else m.scaled(scale) for m in object_masses]
    out = combine_binary_many(scaled)
    # Scaled masses have m(h) ≤ scale < 1, so only a rejection reaches m(h_n) = 1 and no total
    # conflict can occur; kept for scale = 1.
    return out.mass if isinstance(out, BinaryCombination) else _REJECTED


# --------------------------------------------------------------------------------------------
# Problem, theories, search
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SceneProblem:
    """A scene prepared for the search (:func:`prepare_scene`): every theory-independent quantity.

    Attributes
    ----------
    hypotheses : tuple of ObjectHypothesis
    relations : tuple of Relation
        Only those with a rule in the knowledge (the others have no effect).
    priors : tuple of BinaryMass
        The prior of each kept relation.
    knowledge : SceneKnowledge
    config : SceneTheoryConfig
    metric : tuple of BinaryMass
        Stage-1 mass of each hypothesis.
    segments : tuple of int
        All segment ids the hypotheses use, sorted (the genes).
    covers : (n_hypotheses, n_segments) bool array
        ``covers[j, g]``: hypothesis j uses segment ``segments[g]``.
    clash : (n_hypotheses, n_hypotheses) bool array
        Hypotheses sharing a segment (diagonal False).
    """

    hypotheses: tuple[ObjectHypothesis, ...]
    relations: tuple[Relation, ...]
    priors: tuple[BinaryMass, ...]
    knowledge: SceneKnowledge
    config: SceneTheoryConfig
    metric: tuple[BinaryMass, ...]
    segments: tuple[int, ...]
    covers: BoolArray
    clash: BoolArray

    @property
    def n_hypotheses(self) -> int:
        return len(self.hypotheses)


def prepare_scene(
    hypotheses: Sequence[ObjectHypothesis],
    relations: Sequence[Relation] = (),
    knowledge: SceneKnowledge | None = None,
    config: SceneTheoryConfig | None = None,
) -> SceneProblem:
    """Validate the scene and compute the metric masses, the relation priors and the segment clashes.

    Raises
    ------
    InputError
        If a relation refers to a hypothesis index out of range, or an entry has the wrong type.
    """
    kb = SceneKnowledge() if knowledge is None else knowledge
    cfg = SceneTheoryConfig() if config is None else config
    if isinstance(hypotheses, str | bytes) or not isinstance(hypotheses, Iterable):
        raise InputError(f"hypotheses must be a sequence of ObjectHypothesis; got {hypotheses!r}")
    hyps = tuple(hypotheses)
    for i, h in enumerate(hyps):
        if not isinstance(h, ObjectHypothesis):
            raise InputError(f"hypotheses[{i}] must be an ObjectHypothesis; got {type(h).__name__}")
    n = len(hyps)
    kept: list[Relation] = []
    priors: list[BinaryMass] = []
    for r in relations:
        if not isinstance(r, Relation):
            raise InputError(f"relations must hold Relation values; got {type(r).__name__}")
        if r.subject >= n or r.object >= n:
            raise InputError(
                f"relation {r.subject} {r.relation} {r.object} refers to a hypothesis index ≥ {n}, "
                f"the number of hypotheses"
            )
        prior = kb.prior(hyps[r.subject].model, r.relation, hyps[r.object].model)
        if prior is not None and not prior.is_vacuous:
            kept.append(r)
            priors.append(prior)
    segs = tuple(sorted({s for h in hyps for s in h.segments}))
    col = {s: g for g, s in enumerate(segs)}
    covers = np.zeros((n, len(segs)), dtype=bool)
    for j, h in enumerate(hyps):
        covers[j, [col[s] for s in h.segments]] = True
    ci = covers.astype(np.int64)
    clash = (ci @ ci.T) > 0
    np.fill_diagonal(clash, False)
    return SceneProblem(
        hypotheses=hyps,
        relations=tuple(kept),
        priors=tuple(priors),
        knowledge=kb,
        config=cfg,
        metric=tuple(metric_mass(h, kb) for h in hyps),
        segments=segs,
        covers=readonly(covers),
        clash=readonly(clash),
    )


@dataclass(frozen=True, slots=True)
class TheoryMass:
    """The fused mass of one scene theory.

    Attributes
    ----------
    mass : BinaryMass
        Stage-3 mass of the theory; its ``h`` is the fitness.
    impossible : bool
        Some chosen object was rejected (``m(h_n) = 1``): the theory contradicts categorical
        knowledge or evidence.
    object_masses : tuple of BinaryMass
        Stage-2 mass of each chosen hypothesis, in the order of ``chosen``.
    """

    mass: BinaryMass
    impossible: bool
    object_masses: tuple[BinaryMass, ...]


def _check_chosen(problem: SceneProblem, chosen: Iterable[int]) -> tuple[int, ...]:
    raw = list(chosen) if isinstance(chosen, Iterable) and not isinstance(chosen, str | bytes) else None
    ids = None if raw is None else [_whole(c) for c in raw]
    if ids is None or any(i is None for i in ids):
        raise InputError(f"chosen hypothesis indices must be ints (an iterable of them); got {chosen!r}")
    out = sorted({i for i in ids if i is not None})
    n = problem.n_hypotheses
    if out and (out[0] < 0 or out[-1] >= n):
        raise InputError(f"chosen hypothesis indices must lie in 0..{n - 1}; got {out}")
    for a_i, a in enumerate(out):
        for b in out[a_i + 1 :]:
            if problem.clash[a, b]:
                shared = sorted(problem.hypotheses[a].segments & problem.hypotheses[b].segments)
                raise InputError(
                    f"inconsistent theory: hypotheses {a} and {b} both use segment(s) {shared}; "
                    "a segment belongs to one object at most"
                )
    return tuple(out)


def theory_mass(problem: SceneProblem, chosen: Iterable[int]) -> TheoryMass:
    """The three stages for one theory, with the scalar stage functions (the reference).

    Parameters
    ----------
    chosen : iterable of int
        Indices of the hypotheses in the theory (pairwise disjoint segments); every other
        segment is unknown.

    Raises
    ------
    InputError
        If two chosen hypotheses share a segment or an index is out of range.
    """
    ids = _check_chosen(problem, chosen)
    members = set(ids)
    objects = []
    for i in ids:
        pri = [
            p
            for r, p in zip(problem.relations, problem.priors, strict=True)
            if r.subject == i and r.object in members
        ]
        objects.append(semantic_mass(problem.metric[i], pri))  # stage 2
    mass = scene_mass(objects, scale=problem.config.scale)  # stage 3
    return TheoryMass(
        mass=mass, impossible=any(m.is_rejection for m in objects), object_masses=tuple(objects)
    )


class _Fitness:
    """Vectorised stages 2–3 over a batch of theories (boolean selections over hypotheses)."""

    def __init__(self, problem: SceneProblem) -> None:
        n = problem.n_hypotheses
        self.n = n
        self.scale = problem.config.scale
        self.margin = problem.config.fitness == "margin"
        self.m_h = np.array([m.h for m in problem.metric])
        self.m_n = np.array([m.not_h for m in problem.metric])
        self.m_u = np.array([m.ignorance for m in problem.metric])
        r = len(problem.relations)
        order = np.argsort([x.subject for x in problem.relations], kind="stable")
        self.subj = np.array([problem.relations[k].subject for k in order], dtype=np.int64)
        self.obj = np.array([problem.relations[k].object for k in order], dtype=np.int64)
        # Commonality factors of each prior: pl(h) = m(h) + m(h_u), pl(¬h) = m(h_n) + m(h_u), m(h_u).
        pri = [problem.priors[k] for k in order]
        factors = np.array([[p.h + p.ignorance, p.not_h + p.ignorance, p.ignorance] for p in pri]).reshape(
            r, 3
        )
        # Multiplied per subject with reduceat over the relations sorted by subject (no BLAS
        # matrix product: its threads only hurt on these small problems on a busy machine).
        self.factors = [factors[:, k].copy() for k in range(3)]
        self.subjects, self.starts = np.unique(self.subj, return_index=True)
        self.evaluations = 0

    def __call__(self, sel: BoolArray) -> tuple[FloatArray, FloatArray, BoolArray]:
        """Stages 2–3 for each row of ``sel`` (B, n): (scene m(h), scene m(h_n), impossible)."""
        b = sel.shape[0]
        self.evaluations += b
        if self.subj.size:
            active = sel[:, self.subj] & sel[:, self.obj]  # (B, r): both ends in the theory
            q = []
            for f in self.factors:  # Π over each subject's active relations of pl(h), pl(¬h), m(h_u)
                out = np.ones((b, self.n))
                out[:, self.subjects] = np.multiply.reduceat(np.where(active, f, 1.0), self.starts, axis=1)
                q.append(out)
            qh_r, qn_r, qu_r = q
        else:
            qh_r = qn_r = qu_r = np.ones((b, self.n))
        # Stage 2, closed form of Dempster's rule (dempster_shafer module docstring).
        q_h = (self.m_h + self.m_u) * qh_r
        q_n = (self.m_n + self.m_u) * qn_r
        q_u = self.m_u * qu_r
        norm = q_h + q_n - q_u
        ok = norm > TOTAL_CONFLICT_MARGIN
        safe = np.where(ok, norm, 1.0)
        s_h = np.where(ok, np.clip((q_h - q_u) / safe, 0.0, 1.0), 0.0)
        s_n = np.where(ok, np.clip((q_n - q_u) / safe, 0.0, 1.0), 1.0)  # total conflict → rejected
        rejected = s_n >= _CATEGORICAL
        # Stage 3: scale unless rejected, then combine the chosen objects.
        t_h = np.where(rejected, 0.0, s_h * self.scale)
        t_n = np.where(rejected, 1.0, s_n * self.scale)
        pl_h = np.where(sel, 1.0 - t_n, 1.0)
        pl_n = np.where(sel, 1.0 - t_h, 1.0)
        u = np.where(sel, np.clip(1.0 - t_h - t_n, 0.0, 1.0), 1.0)
        Qh, Qn, Qu = pl_h.prod(axis=1), pl_n.prod(axis=1), u.prod(axis=1)
        nrm = Qh + Qn - Qu
        good = nrm > TOTAL_CONFLICT_MARGIN
        safe_n = np.where(good, nrm, 1.0)
        scene_h = np.where(good, np.clip((Qh - Qu) / safe_n, 0.0, 1.0), 0.0)
        scene_n = np.where(good, np.clip((Qn - Qu) / safe_n, 0.0, 1.0), 1.0)
        impossible = np.any(rejected & sel, axis=1)
        return scene_h, scene_n, impossible

    def rank(self, sel: BoolArray) -> FloatArray:
        """Search key: the fitness for possible theories, −2 for impossible ones."""
        h, n, imp = self(sel)
        return np.where(imp, -2.0, h - n if self.margin else h)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SceneTheory:
    """The best scene theory found.

    Attributes
    ----------
    chosen : tuple of int
        Indices of the hypotheses in the theory, sorted.
    assignment : tuple of int
        For each segment of :attr:`SceneProblem.segments`, the index of the hypothesis that
        explains it, or −1 (unknown object).
    mass : BinaryMass
        The theory's fused mass (stage 3); ``mass.h`` is its fitness.
    impossible : bool
        True only if every theory is impossible, which cannot happen (the all-unknown theory is
        always possible); kept for callers that evaluate given theories.
    object_masses : tuple of BinaryMass
        Stage-2 mass of each chosen hypothesis (order of ``chosen``): the per-object (belief,
        disbelief, ignorance) for the output.
    fitness : float
        What the search maximised: ``mass.h`` (or ``mass.h − mass.not_h`` with
        ``fitness="margin"``); −2 if impossible.
    evaluations : int
        Theories evaluated.
    generations : int
        Generations run (0 for brute force).
    """

    chosen: tuple[int, ...]
    assignment: tuple[int, ...]
    mass: BinaryMass
    impossible: bool
    object_masses: tuple[BinaryMass, ...]
    fitness: float
    evaluations: int
    generations: int = 0

    def accepted(self, margin: float = 0.0) -> tuple[int, ...]:
        """The chosen hypotheses whose own belief exceeds their disbelief by more than ``margin``.

        Not in the paper (module docstring): a decision rule for the output that drops objects the
        theory holds only because nothing better explains their segments.
        """
        mg = check_finite(margin, "margin")
        return tuple(j for j, m in zip(self.chosen, self.object_masses, strict=True) if m.h - m.not_h > mg)


def _result(problem: SceneProblem, sel: BoolArray, evaluations: int, generations: int) -> SceneTheory:
    chosen = tuple(int(j) for j in np.flatnonzero(sel))
    tm = theory_mass(problem, chosen)
    if tm.impossible:
        fitness = -2.0
    elif problem.config.fitness == "margin":
        fitness = tm.mass.h - tm.mass.not_h
    else:
        fitness = tm.mass.h
    assignment = np.full(len(problem.segments), -1, dtype=np.int64)
    for j in chosen:
        assignment[problem.covers[j]] = j
    return SceneTheory(
        chosen=chosen,
        assignment=tuple(int(a) for a in assignment),
        mass=tm.mass,
        impossible=tm.impossible,
        object_masses=tm.object_masses,
        fitness=fitness,
        evaluations=evaluations,
        generations=generations,
    )


def search_brute_force(problem: SceneProblem, *, max_hypotheses: int = 18) -> SceneTheory:
    """The best theory by enumerating every consistent theory (exponential; small scenes).

    Ties go to the theory enumerated first (fewer hypotheses, lower indices first is not
    guaranteed); the fitness is what tests compare.

    Raises
    ------
    InputError
        If the scene has more than ``max_hypotheses`` hypotheses.
    """
    if not isinstance(problem, SceneProblem):
        raise InputError(f"problem must be a SceneProblem from prepare_scene; got {type(problem).__name__}")
    if _whole(max_hypotheses) is None:
        raise InputError(f"max_hypotheses must be an integer; got {max_hypotheses!r}")
    n = problem.n_hypotheses
    if n > int(max_hypotheses):
        raise InputError(
            f"brute force over {n} hypotheses is too large (limit max_hypotheses={max_hypotheses}); "
            "use search_ga"
        )
    fit = _Fitness(problem)
    rows: list[BoolArray] = []

    def extend(j: int, sel: BoolArray, blocked: BoolArray) -> None:
        if j == n:
            rows.append(sel.copy())
            return
        extend(j + 1, sel, blocked)
        if not blocked[j]:
            sel[j] = True
            extend(j + 1, sel, blocked | problem.clash[j])
            sel[j] = False

    extend(0, np.zeros(n, dtype=bool), np.zeros(n, dtype=bool))
    best_key, best = -np.inf, np.zeros(n, dtype=bool)
    for start in range(0, len(rows), 4096):
        batch = np.array(rows[start : start + 4096]).reshape(-1, n)
        keys = fit.rank(batch)
        i = int(np.argmax(keys))
        if keys[i] > best_key + 1e-12:
            best_key, best = float(keys[i]), batch[i]
    return _result(problem, best, fit.evaluations, 0)


class _Search:
    """Moves of the genetic search on boolean selections (module docstring)."""

    def __init__(self, problem: SceneProblem, rng: np.random.Generator) -> None:
        self.p = problem
        self.rng = rng
        self.fit = _Fitness(problem)
        self.n = problem.n_hypotheses
        self.clash = np.asarray(problem.clash)
        self.covers = np.asarray(problem.covers)
        # Candidates of each segment: the hypotheses covering it.
        self.seg_cands: list[IntArray] = [
            np.flatnonzero(self.covers[:, g]) for g in range(self.covers.shape[1])
        ]

    def insert(self, sel: BoolArray, j: int) -> BoolArray:
        out = sel & ~self.clash[j]
        out[j] = True
        return out

    def neighbours(self, sel: BoolArray) -> BoolArray:
        """All single-gene substitutions of one theory: (n, n), row j toggles hypothesis j."""
        on = np.broadcast_to(sel, (self.n, self.n)) & ~self.clash  # insert j: drop clashing
        on = on.copy()
        on[np.arange(self.n), np.arange(self.n)] = ~sel  # toggle j itself
        return on

    def random_theory(self) -> BoolArray:
        sel = np.zeros(self.n, dtype=bool)
        blocked = np.zeros(self.n, dtype=bool)
        for j in self.rng.permutation(self.n):
            if not blocked[j] and self.rng.random() < 0.5:
                sel[j] = True
                blocked |= self.clash[j]
        return sel

    def genes(self, sel: BoolArray) -> IntArray:
        g = np.full(self.covers.shape[1], -1, dtype=np.int64)
        for j in np.flatnonzero(sel):
            g[self.covers[j]] = j
        return g

    def crossover(self, a: BoolArray, b: BoolArray) -> BoolArray:
        ga, gb = self.genes(a), self.genes(b)
        pick = self.rng.random(ga.size) < 0.5
        child = np.where(pick, ga, gb)
        sel = np.zeros(self.n, dtype=bool)
        for j in np.unique(child[child >= 0]):
            sel[j] = bool(np.all(child[self.covers[j]] == j))  # kept only if it has all its segments
        return sel

    def mutate(self, sel: BoolArray) -> BoolArray:
        if not self.seg_cands:
            return sel
        g = int(self.rng.integers(len(self.seg_cands)))
        cands = self.seg_cands[g]
        k = int(self.rng.integers(cands.size + 1))
        if k == cands.size:  # the segment becomes unknown
            out = sel.copy()
            out[cands] = False
            return out
        return self.insert(sel, int(cands[k]))

    def local_search(self, pop: BoolArray) -> tuple[BoolArray, FloatArray]:
        """Best-improvement single-gene substitutions for every individual, batched."""
        pop = pop.copy()
        keys = self.fit.rank(pop)
        active = np.ones(pop.shape[0], dtype=bool)
        for _ in range(self.p.config.max_local_steps):
            idx = np.flatnonzero(active)
            if idx.size == 0 or self.n == 0:
                break
            cand = np.concatenate([self.neighbours(pop[i]) for i in idx])
            ck = self.fit.rank(cand).reshape(idx.size, self.n)
            best = np.argmax(ck, axis=1)
            gain = ck[np.arange(idx.size), best] > keys[idx] + 1e-12
            for r, i in enumerate(idx):
                if gain[r]:
                    pop[i] = cand[r * self.n + best[r]]
                    keys[i] = ck[r, best[r]]
                else:
                    active[i] = False
        return pop, keys

    def tournament(self, keys: FloatArray) -> int:
        k = self.p.config.tournament
        cands = self.rng.integers(keys.size, size=k)
        return int(cands[np.argmax(keys[cands])])


def search_ga(problem: SceneProblem, *, rng: int | np.random.Generator | None = None) -> SceneTheory:
    """The scene theory with the highest m(h), by the genetic algorithm with local search (§4.4).

    Parameters
    ----------
    problem : SceneProblem
        From :func:`prepare_scene`; its config sets the search parameters.
    rng : int, Generator or None
        Seed or generator (same seed, same result).

    Returns
    -------
    SceneTheory
        The best theory met (never impossible: the all-unknown theory is always available).
    """
    if not isinstance(problem, SceneProblem):
        raise InputError(f"problem must be a SceneProblem from prepare_scene; got {type(problem).__name__}")
    gen = as_rng(rng)
    cfg = problem.config
    n = problem.n_hypotheses
    s = _Search(problem, gen)
    if n == 0:
        return _result(problem, np.zeros(0, dtype=bool), 0, 0)
    pop = np.array([np.zeros(n, dtype=bool)] + [s.random_theory() for _ in range(cfg.population - 1)])
    pop, keys = s.local_search(pop)
    best_i = int(np.argmax(keys))
    best, best_key = pop[best_i].copy(), float(keys[best_i])
    stale = 0
    generations = 0
    for _ in range(cfg.generations):
        generations += 1
        order = np.argsort(-keys, kind="stable")
        children = [pop[i].copy() for i in order[: cfg.elite]]
        while len(children) < cfg.population:
            a = pop[s.tournament(keys)]
            crossed = gen.random() < cfg.crossover_rate
            child = s.crossover(a, pop[s.tournament(keys)]) if crossed else a.copy()
            if gen.random() < cfg.mutation_rate:
                child = s.mutate(child)
            children.append(child)
        pop, keys = s.local_search(np.array(children))
        i = int(np.argmax(keys))
        if keys[i] > best_key + 1e-12:
            best, best_key, stale = pop[i].copy(), float(keys[i]), 0
        else:
            stale += 1
            if stale >= cfg.patience:
                break
    return _result(problem, best, s.fit.evaluations, generations)
