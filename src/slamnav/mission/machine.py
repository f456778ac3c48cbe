"""The mission's explicit state machine: to_goal → plan → to_home → done, or failed.

:func:`transition` is a pure function of the current state and the outcome of what
that state did; :func:`slamnav.mission.run.run_mission` only executes states and feeds
their outcomes back. Outcomes are the status strings of the legs and the planner:

======== =============================================== ===================
state    outcome                                         next state
======== =============================================== ===================
to_goal  "reached"                                       plan
to_goal  "local_minimum" | "collision" | "timeout" | …  failed(to_goal: …)
plan     "reached" (a route was found)                   to_home
plan     "no_path"                                       failed(plan: …), or
                                                         to_home on the old
                                                         route when replanning
to_home  "reached"                                       done
to_home  "replan"                                        plan
to_home  "collision" | "timeout" | …                     failed(to_home: …)
======== =============================================== ===================

Examples
--------
>>> s = START
>>> for outcome in ("reached", "reached", "reached"):
...     s = transition(s, outcome)
>>> s.name, s.terminal
('done', True)
>>> transition(START, "local_minimum").reason
'to_goal: local_minimum'
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["STATES", "MissionState", "START", "transition", "run_machine"]

STATES = ("to_goal", "plan", "to_home", "done", "failed")
"""Every state name."""


@dataclass(frozen=True)
class MissionState:
    """A state of the mission.

    Attributes
    ----------
    name : str
        One of :data:`STATES`.
    reason : str
        Why the mission failed (``failed`` only): ``"<state>: <outcome>[ (detail)]"``.
    has_route : bool
        A route home exists already (a failed replan keeps following it).
    """

    name: str
    reason: str = ""
    has_route: bool = False

    def __post_init__(self):
        if self.name not in STATES:
            raise ValueError(f"unknown mission state {self.name!r}")

    @property
    def terminal(self) -> bool:
        """``done`` or ``failed``: nothing follows."""
        return self.name in ("done", "failed")

    def __str__(self) -> str:
        return f"failed({self.reason})" if self.name == "failed" else self.name


START = MissionState("to_goal")
"""The initial state."""


def _failed(state: MissionState, outcome: str, detail: str) -> MissionState:
    why = f"{state.name}: {outcome}" + (f" ({detail})" if detail else "")
    return MissionState("failed", why, state.has_route)


def transition(state: MissionState, outcome: str, detail: str = "") -> MissionState:
    """The state after ``state`` ended with ``outcome``.

    Parameters
    ----------
    state : MissionState
        Not terminal.
    outcome : str
        Status of what the state did (see the module table).
    detail : str
        Added to a failure reason (e.g. the planner's reason).

    Returns
    -------
    MissionState

    Raises
    ------
    ValueError
        ``state`` is terminal.
    """
    if state.terminal:
        raise ValueError(f"the mission is over ({state}); no transition from it")
    if state.name == "to_goal":
        return MissionState("plan") if outcome == "reached" else \
            _failed(state, outcome, detail)
    if state.name == "plan":
        if outcome == "reached":
            return MissionState("to_home", has_route=True)
        if state.has_route:  # a failed replan: keep the route we have
            return MissionState("to_home", has_route=True)
        return _failed(state, outcome, detail)
    # to_home
    if outcome == "reached":
        return MissionState("done", has_route=True)
    if outcome == "replan":
        return MissionState("plan", has_route=True)
    return _failed(state, outcome, detail)


def run_machine(outcomes, state: MissionState = START) -> list[MissionState]:
    """The states visited for a sequence of outcomes (for tests and logs).

    Parameters
    ----------
    outcomes : iterable of str or (str, str)
        Outcome, or (outcome, detail), of each state in turn.
    state : MissionState

    Returns
    -------
    list of MissionState
        ``state`` first; stops at a terminal state.
    """
    seen = [state]
    for item in outcomes:
        if state.terminal:
            break
        outcome, detail = (item, "") if isinstance(item, str) else item
        state = transition(state, outcome, detail)
        seen.append(state)
    return seen
