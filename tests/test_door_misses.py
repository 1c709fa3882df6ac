"""experiments.door_misses' sorting of an episode, by hand (the rollouts are the shipped runs', docs/experiment-log.md)."""

from experiments.door_misses import OUTCOMES, outcome


def test_each_outcome_by_hand():
    success, other_door, short, reached, elsewhere = OUTCOMES
    assert outcome(True, 0.21, 0.0, True) == success
    assert outcome(False, 0.01, 0.25, False) == other_door  # another door opened, the goal barely touched
    assert outcome(False, 0.194, 0.0, True) == short  # the right door pulled 19.4 cm: just short of 20
    assert outcome(False, 0.05, 0.21, True) == other_door  # another door opened wins over a short pull
    assert outcome(False, 0.01, 0.03, True) == reached  # nearest the goal handle, nothing pulled 2 cm
    assert outcome(False, 0.0, 0.1, False) == elsewhere  # nearest another handle, none opened
