"""units.sqlite (pcnav.experiment.units): a study's units that are not trials, whole in
and whole out, refused under another identity or when changed on disk, and run on the
shared backend (resumed: a stored unit never reruns)."""

import sqlite3
from dataclasses import dataclass

import pytest

from pcnav.errors import PcnavError
from pcnav.experiment.backend import Job
from pcnav.experiment.store import CorruptTrialError, ResultsMismatchError
from pcnav.experiment.units import UnitPlan, UnitResult, UnitStore, run_units

IDENTITY = {"config": {"seed": 1, "steps": 256}}


def unit(name, value):
    return UnitResult(name, {"kind": "toy", "n": len(name)}, {"value": value, "xs": [0.5, 1.5]})


def test_units_go_in_whole_and_come_out_the_same(tmp_path):
    database = tmp_path / "units.sqlite"
    with UnitStore.open(database, IDENTITY) as store:
        store.add(unit("a", 1.25))
        store.add(unit("b", -3))
    with UnitStore.read(database, IDENTITY) as store:
        assert store.names() == {"a", "b"}
        assert store.results() == [unit("a", 1.25), unit("b", -3)]
    with UnitStore.open(database, IDENTITY) as store, pytest.raises(PcnavError, match="unit a"):
        store.add(unit("a", 2.0))  # a unit is stored once
    with UnitStore.read(database) as store:
        assert store.results() == [unit("a", 1.25), unit("b", -3)]  # the failed add left none


def test_units_of_another_identity_are_refused_naming_the_difference(tmp_path):
    database = tmp_path / "units.sqlite"
    with UnitStore.open(database, IDENTITY) as store:
        store.add(unit("a", 1.0))
    other = {"config": {"seed": 1, "steps": 512}}
    for check in (lambda: UnitStore.open(database, other), lambda: UnitStore.check(database, other),
                  lambda: UnitStore.read(database, other)):
        with pytest.raises(ResultsMismatchError, match=r"config\.steps is 256 there, 512 here"):
            check()
    # A key the store lacks matches when this run holds its default (an older pcnav's units).
    grown = {"config": {**IDENTITY["config"], "new_key": 0}}
    UnitStore.check(database, grown, {"config": {"new_key": 0}})
    with pytest.raises(ResultsMismatchError, match="new_key missing"):
        UnitStore.check(database, {"config": {**IDENTITY["config"], "new_key": 1}},
                        {"config": {"new_key": 0}})
    UnitStore.check(tmp_path / "absent.sqlite", other)  # nothing stored: nothing to refuse
    assert not (tmp_path / "absent.sqlite").exists()


def test_a_store_that_holds_no_unit_is_stamped_afresh(tmp_path):
    database = tmp_path / "units.sqlite"
    UnitStore.open(database, IDENTITY).close()
    other = {"config": {"seed": 2}}
    with UnitStore.open(database, other) as store:
        store.add(unit("a", 1.0))
    UnitStore.check(database, other)


def test_a_unit_changed_on_disk_is_refused_naming_it(tmp_path):
    database = tmp_path / "units.sqlite"
    with UnitStore.open(database, IDENTITY) as store:
        store.add(unit("a", 1.0))
    with sqlite3.connect(database) as db:
        db.execute("UPDATE units SET result = '{\"value\": 0.0, \"xs\": [0.5, 1.5]}'")
    with UnitStore.read(database) as store, pytest.raises(CorruptTrialError, match="unit a"):
        store.results()


def test_a_file_that_is_no_store_is_refused(tmp_path):
    (tmp_path / "units.sqlite").write_text("not a database")
    with pytest.raises(ResultsMismatchError, match="not a results database"):
        UnitStore.open(tmp_path / "units.sqlite", IDENTITY)


@dataclass(frozen=True)
class Square:
    n: int

    @property
    def name(self):
        return f"square_{self.n}"


def _setup(payload):
    return {"offset": payload["offset"], "ran": []}


def _square(state, spec):
    state["ran"].append(spec.n)
    return UnitResult(spec.name, {"n": spec.n}, {"square": spec.n ** 2 + state["offset"]})


def test_run_units_stores_each_unit_and_resumes_on_any_workers(tmp_path, capsys):
    job = Job(_setup, _square, {"offset": 1})
    state = _setup(job.payload)
    plan = UnitPlan([Square(n) for n in range(3)], job, state)
    assert run_units(plan, tmp_path / "out", IDENTITY, None, workers=1, progress=False,
                     what="toy") == 3
    assert "3 of 3 toy units to run on 1 worker;" in capsys.readouterr().out
    assert state["ran"] == [0, 1, 2]  # in this process, on its state
    grown = UnitPlan([Square(n) for n in range(5)], job, state)
    assert run_units(grown, tmp_path / "out", IDENTITY, None, workers=2, progress=False) == 2
    assert "2 of 5 units to run on 2 workers;" in capsys.readouterr().out
    assert state["ran"] == [0, 1, 2]  # the two new units ran in the worker processes
    with UnitStore.read(tmp_path / "out" / "units.sqlite") as store:
        assert [u.result["square"] for u in store.results()] == [1, 2, 5, 10, 17]
    assert (tmp_path / "out" / ".pcnav-folder").is_file()  # the output-folder contract
