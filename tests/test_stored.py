"""The synthesis's stored solutions (:mod:`rbfanalysis.design.stored`): a second synthesis of a
spec makes no solve and gives the first one's design; a stored file that belongs to another key,
is damaged, or holds gains whose certificate fails is not used (the design is solved again and
the file replaced). Each test has its own folder of stored solutions (the derivations' and
the proofs' caches stay the user's: cold, they would cost minutes); the syntheses skip the proof
(``prove=False``).
"""

import json
from dataclasses import replace

import pytest

import rbfanalysis as rbf
from rbfanalysis.design import stored, synthesis

SPEC = rbf.DEFAULT_SPEC


def _folder(monkeypatch, folder):
    monkeypatch.setattr(stored, "_path", lambda key, cache_dir=None: folder / f"{key}.json")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    _folder(monkeypatch, tmp_path / "designs")
    return tmp_path / "designs"


@pytest.fixture
def solves(monkeypatch):
    """The IPOPT solves the synthesis makes, counted."""
    calls = []
    real = synthesis._solve

    def counted(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(synthesis, "_solve", counted)
    return calls


def _same_design(a, b):
    assert (a.gains, a.settings, a.solver, a.choices, a.uncertainty_checked) == \
        (b.gains, b.settings, b.solver, b.choices, b.uncertainty_checked)
    assert a.certificate.to_dict() == b.certificate.to_dict()


def test_a_second_synthesis_makes_no_solve_and_gives_the_same_design(cache, solves):
    first = rbf.synthesize(SPEC, prove=False)
    n = len(solves)
    assert n >= 1 and first.certificate.holds
    files = list(cache.glob("*.json"))
    assert [f.stem for f in files] == [stored.solution_key(SPEC, True, 6, False)]
    again = rbf.synthesize(SPEC, prove=False)
    assert len(solves) == n  # no solve
    _same_design(first, again)
    # another argument is another key: solved again
    rbf.synthesize(SPEC, prove=False, max_rounds=5)
    assert len(solves) > n and len(list(cache.glob("*.json"))) == 2


def test_the_key_holds_every_field_of_the_spec_and_the_arguments():
    base = stored.solution_key(SPEC, True, 6, True)
    others = [stored.solution_key(SPEC.replace(margin=SPEC.margin * (1 + 1e-12)), True, 6, True),
              stored.solution_key(SPEC.replace(delay_steps=1), True, 6, True),
              stored.solution_key(SPEC, False, 6, True), stored.solution_key(SPEC, True, 5, True),
              stored.solution_key(SPEC, True, 6, False)]
    assert len({base, *others}) == 6
    assert stored.solution_key(SPEC, True, 6, True) == base  # and nothing else: deterministic


@pytest.mark.parametrize("damage", ["other key", "not json", "no gains", "failing gains"])
def test_a_stored_solution_is_used_only_when_it_is_this_specs_and_certifies(cache, solves,
                                                                            damage):
    first = rbf.synthesize(SPEC, prove=False)
    n = len(solves)
    path, = cache.glob("*.json")
    data = json.loads(path.read_text())
    if damage == "other key":
        data["key"] = "0" * 64
    elif damage == "no gains":
        del data["gains"]
    elif damage == "failing gains":
        # a valid file whose gains break the certificate (k_v = 0.999 fails (46), the
        # Lyapunov ball, the bound and the stability): certified again, refused, solved again
        data["gains"]["k_v"] = 0.999
    text = "{not json" if damage == "not json" else json.dumps(data)
    path.write_text(text)
    again = rbf.synthesize(SPEC, prove=False)
    assert len(solves) > n  # solved again
    _same_design(first, replace(again, solver=first.solver))
    assert json.loads(path.read_text())["gains"]["k_v"] == first.gains.k_v  # replaced


def test_an_unwritable_cache_costs_time_not_the_design(tmp_path, monkeypatch, solves):
    blocker = tmp_path / "file"
    blocker.write_text("")
    _folder(monkeypatch, blocker / "designs")  # under a file: no folder can be made
    design = rbf.synthesize(SPEC, prove=False)
    assert design.certificate.holds and solves
