"""The typed records of one decision: :class:`DriveLog`, what the drive loop
(:class:`beexp.sim.navigation.motion.Driving`) writes while the robot follows a decision's path, and
:class:`DecisionRecord`, what the env reports of the decision (``info["decision"]`` after
every ``step``).

A :class:`DecisionRecord`'s stored fields carry the names and the order of the result store's
``decisions`` columns (:data:`beexp.experiment.schema.SCHEMAS`, less the key columns), so the
runner writes them without renaming (docs/architecture.md, "How to add a stored column").
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields


def stored(doc: str, nullable: bool = False):
    """A field that is a column of the ``decisions`` table: its description in the store's
    schema, and whether it may be null (:data:`beexp.experiment.schema.SCHEMAS` is built from
    these, its type from the field's annotation)."""
    return field(metadata={"stored": True, "doc": doc, "nullable": nullable})


@dataclass
class DriveLog:
    """What one decision's drive records (:meth:`beexp.sim.navigation.motion.Driving._drive`).

    Attributes:
        step_coverage, step_entropy: coverage (0–1) and Shannon map entropy (nats) after each
            motion step.
        replans_at_m: ``path_m`` at each re-plan of the path because it became blocked
            (strictly increasing; its length is the number of re-plans).
        end: why the decision ended (:data:`beexp.sim.navigation.motion.DECISION_ENDS`; None: no
            drive).
        collisions: motion steps the ground truth cut short (:func:`~beexp.sim.navigation.
            motion.advance` stopped the robot before a cell it cannot stand on).
    """

    step_coverage: list = field(default_factory=list)
    step_entropy: list = field(default_factory=list)
    replans_at_m: list = field(default_factory=list)
    end: str | None = None
    collisions: int = 0


@dataclass(frozen=True, slots=True)
class DecisionRecord:
    """One decision as the env reports it: ``info["decision"]`` after each ``step``.

    Stored in the ``decisions`` table (:func:`stored_columns`):
        step: motion steps so far, after this decision's motion.
        action: the action index (into the scorers, or the candidate row / index).
        alpha: the Prelec α of the scorer (1 for Shannon; NaN when not behavioral entropy).
        scorer: the scorer used, e.g. ``behavioral:0.2``; ``candidate`` when the caller chose
            the candidate (``observation=candidates``, :meth:`~beexp.sim.env.ExplorationEnv.
            step_to_candidate`).
        coverage, map_entropy: coverage (0–1) and Shannon map entropy (nats, Eq. 3.7) after it.
        n_candidates: reachable frontier candidates at the decision.
        chosen_row, chosen_col: the chosen candidate (None: there was none).
        utility: the utility of the choice (Eq. 4.6; NaN when the scorer reports none).
        reward: the decision's reward (Eq. 4.1 or 4.2).
        goal_reached: the robot arrived at the candidate (False: unreachable, or cut short).
        replans: re-plans of the decision's path because it became blocked.
        misclassified, unsafe_free: the belief's map accuracy after it (:meth:`beexp.sim.maps.
            world.World.map_accuracy`, docs/noise.md): the share of its known cells on the
            wrong side, and of them those believed free that are occupied. Computed when the
            sensor or the pose is uncertain; with the exact sensor at the true pose the belief
            is exactly right, so both are 0 (tested against the computation).

    Not stored as decision columns:
        alpha_choices: α → the candidate BE(α) would have chosen, for α in
            ``analysis_alphas`` (the ``alpha_choices`` table).
        step_coverage, step_entropy: after each motion step (the ``steps`` table).
        replans_at_m: ``path_m`` at each re-plan (strictly increasing).
        decision_end: why it ended (:data:`beexp.sim.navigation.motion.DECISION_ENDS`; None:
            no goal).
        action_valid: (``candidates`` design) the row held a candidate (else: row 0).
    """

    step: int = stored("motion steps so far, after this decision's motion")
    action: int = stored("action index into the method's scorers")
    alpha: float = stored("Prelec α of the scorer (1 for Shannon; null: not BE)", nullable=True)
    scorer: str = stored("scorer used, e.g. behavioral:0.2")
    coverage: float = stored("coverage after the decision")
    map_entropy: float = stored("Shannon map entropy after the decision, nats")
    n_candidates: int = stored("reachable frontier candidates at the decision")
    chosen_row: int | None = stored("row of the chosen candidate (null: none)", nullable=True)
    chosen_col: int | None = stored("its column", nullable=True)
    utility: float = stored("utility of the choice (Eq. 4.6; -path for nearest)", nullable=True)
    reward: float = stored("reward of the decision")
    goal_reached: bool = stored("the robot arrived at the chosen candidate")
    replans: int = stored("re-plans of the decision's path because it was blocked")
    misclassified: float = stored("share of known cells misclassified (null: not recorded)", True)
    unsafe_free: float = stored("share of known cells believed free, truly occupied", True)
    alpha_choices: dict = field(default_factory=dict)
    step_coverage: list = field(default_factory=list)
    step_entropy: list = field(default_factory=list)
    replans_at_m: list = field(default_factory=list)
    decision_end: str | None = None
    action_valid: bool = True

    @classmethod
    def of(cls, log: DriveLog, **fields) -> DecisionRecord:
        """The record of a decision whose drive wrote ``log``; ``fields`` the rest."""
        return cls(
            replans=len(log.replans_at_m), step_coverage=log.step_coverage,
            step_entropy=log.step_entropy, replans_at_m=log.replans_at_m,
            decision_end=log.end, **fields,
        )  # fmt: skip

    @property
    def chosen(self) -> tuple[int, int] | None:
        """The chosen candidate (row, col), None when there was none."""
        return None if self.chosen_row is None else (self.chosen_row, self.chosen_col)


def stored_fields() -> tuple:
    """The :class:`DecisionRecord` fields the ``decisions`` table stores, in its order
    (``dataclasses.Field``: the annotation, and the ``doc`` and ``nullable`` of
    :func:`stored` in ``metadata``)."""
    return tuple(f for f in fields(DecisionRecord) if f.metadata.get("stored"))


def stored_columns() -> tuple[str, ...]:
    """The names of :func:`stored_fields`: the decisions table's columns after its key."""
    return tuple(f.name for f in stored_fields())
