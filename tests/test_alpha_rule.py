"""The α rule of the robust designs (``aw.study.bench_study.alpha_rule``) on designs whose
certified γ is given, so the expected choice follows from the rule's statement alone."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from aw.study.bench_study import alpha_rule

GRID = (1.0, 1e-1, 1e-2, 1e-3)


def designs(gammas: dict[float, float]):
    solved: list[float] = []

    def at(alpha):
        solved.append(alpha[1])
        return SimpleNamespace(gamma_certified=gammas[alpha[1]], h2_bound=1.0 / alpha[1])

    return at, solved


@pytest.mark.parametrize("first", [False, True])
def test_the_first_grid_point_that_certifies_is_chosen(first):
    at, solved = designs({1.0: 0.5, 1e-1: 1.2, 1e-2: 2.0, 1e-3: 3.0})
    choice, d = alpha_rule(at, GRID, 1.0, most_robust_first=first)
    assert choice.alpha == (1.0, 1e-1) and choice.covers_actuator and d.gamma_certified == 1.2
    assert solved == ([1e-3] if first else []) + [1.0, 1e-1]
    assert [t[0] for t in choice.tried] == sorted(solved, reverse=True)  # grid order


def test_none_certifies_every_point_tried_the_last_chosen():
    at, solved = designs({1.0: 0.1, 1e-1: 0.2, 1e-2: 0.3, 1e-3: 0.4})
    choice, d = alpha_rule(at, GRID, 1.0)
    assert choice.alpha == (1.0, 1e-3) and not choice.covers_actuator
    assert solved == list(GRID) and len(choice.tried) == 4 and d.gamma_certified == 0.4


def test_most_robust_first_settles_at_once_where_it_does_not_certify():
    at, solved = designs({1.0: 0.1, 1e-1: 0.2, 1e-2: 0.3, 1e-3: 0.4})
    choice, _ = alpha_rule(at, GRID, 1.0, most_robust_first=True)
    assert solved == [1e-3] and choice.alpha == (1.0, 1e-3) and not choice.covers_actuator
    assert choice.tried == ((1e-3, 0.4, 1000.0),)


def test_the_target_must_be_exceeded():
    at, _ = designs({1.0: 1.0, 1e-1: 1.0, 1e-2: 1.0, 1e-3: 1.0})
    choice, _ = alpha_rule(at, GRID, 1.0)
    assert not choice.covers_actuator and choice.alpha == (1.0, 1e-3)
