"""The mission state machine: a pure transition function."""

import pytest

from slamnav.mission.machine import START, STATES, MissionState, run_machine, transition


def names(states):
    return [str(s) for s in states]


def test_nominal_mission_visits_every_leg_in_order():
    seen = run_machine(["reached", "reached", "reached"])
    assert names(seen) == ["to_goal", "plan", "to_home", "done"]
    assert seen[-1].terminal and seen[-1].reason == ""


@pytest.mark.parametrize("outcome", ["local_minimum", "collision", "timeout"])
def test_failed_way_out_names_the_leg_and_the_cause(outcome):
    s = transition(START, outcome)
    assert s.name == "failed"
    assert s.reason == f"to_goal: {outcome}"
    assert str(s) == f"failed(to_goal: {outcome})"


def test_no_path_fails_with_the_planner_reason():
    s = run_machine(["reached", ("no_path", "unreachable")])[-1]
    assert s.name == "failed"
    assert s.reason == "plan: no_path (unreachable)"


def test_replanning_loops_and_a_failed_replan_keeps_the_old_route():
    seen = run_machine(["reached", "reached", "replan", "no_path", "replan", "reached",
                        "reached"])
    assert names(seen) == ["to_goal", "plan", "to_home", "plan", "to_home", "plan",
                           "to_home", "done"]
    assert all(s.has_route for s in seen[2:])


def test_failure_on_the_way_home():
    s = run_machine(["reached", "reached", "collision"])[-1]
    assert s.name == "failed" and s.reason == "to_home: collision"


def test_terminal_states_accept_no_transition():
    done = MissionState("done")
    with pytest.raises(ValueError):
        transition(done, "reached")
    with pytest.raises(ValueError):
        transition(MissionState("failed", "x"), "reached")
    # run_machine stops at the first terminal state
    assert len(run_machine(["timeout", "reached", "reached"])) == 2


def test_unknown_state_name_is_refused():
    with pytest.raises(ValueError):
        MissionState("flying")
    assert set(STATES) == {"to_goal", "plan", "to_home", "done", "failed"}
