"""Closed-loop reaction latency: onsets from the labelling expert's corrections, each actor's command
change projected onto the expert's correction, steps until half of it."""

import numpy as np

from tacforcing.server.imitation.reactions import closed_loop_reactions, onset_corrections, reaction_summary


def corrections(changed: dict[int, float], length: int = 30) -> list:
    """The expert's boundary records: a correction of +changed[t] on channel 6 at boundary t."""
    out = []
    for t in range(0, length, 5):
        delta = np.zeros(16)
        delta[6] = changed.get(t, 0.0)
        out.append((t, None, None, delta))
    return out


def step_at(t: int, size: float = 1.0, length: int = 30) -> np.ndarray:
    commands = np.zeros((length, 16))
    commands[t:, 6] = size
    return commands


def test_onsets_start_reactions_and_skip_their_continuation_and_the_first_block():
    found = onset_corrections(corrections({0: 1.0, 10: 1.0, 15: 1.0, 25: 2.0}), 5)
    assert [t for t, _ in found] == [10, 25]


def test_latency_of_each_actor_from_the_onset():
    records = closed_loop_reactions(step_at(10), step_at(13), corrections({10: 1.0}), 5)
    assert records == [{"step": 10, "expert_latency": 0, "policy_latency": 3}]
    blind = closed_loop_reactions(step_at(10), np.zeros((30, 16)), corrections({10: 1.0}), 5)
    wrong_way = closed_loop_reactions(step_at(10), step_at(10, -1.0), corrections({10: 1.0}), 5)
    late = closed_loop_reactions(step_at(10), step_at(21), corrections({10: 1.0}), 5)  # past 2 blocks
    wander = step_at(12) - step_at(14)  # crosses half at step 12, back at 14: no reaction
    wandering = closed_loop_reactions(step_at(10), wander, corrections({10: 1.0}), 5)
    assert blind[0]["policy_latency"] is None and wrong_way[0]["policy_latency"] is None
    assert late[0]["policy_latency"] is None and wandering[0]["policy_latency"] is None
    summary = reaction_summary(records + blind)
    assert summary == {
        "onsets": 2,
        "expert_reacted_fraction": 1.0,
        "expert_latency_steps_median": 0.0,
        "policy_reacted_fraction": 0.5,
        "policy_latency_steps_median": 3.0,
    }
    assert reaction_summary([]) is None
