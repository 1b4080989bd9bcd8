"""batch_diff matches two runs.csv files by their labels and tells runs flown the same from the others."""

from pathlib import Path

import pytest

from covert_sumo.errors import InputFileError
from covert_sumo.studies.batch_diff import compare, main

HEAD = "key,state,route,seed,team.uavs,energy_j,in_zone_share,replans,slots,wall_s,error\n"
BEFORE = ("a1,done,r1,1,2,100.5,0.9,10,50,3.1,\n"
          "a2,done,r1,2,2,200.25,0.8,12,50,2.9,\n"
          "a3,done,r2,1,2,300.0,0.7,11,40,4.0,\n"
          "a4,done,r2,1,3,301.0,0.75,13,40,4.5,\n")


def _csv(path: Path, rows: str, head: str = HEAD) -> Path:
    path.write_text(head + rows, encoding="utf-8")
    return path


def test_runs_are_the_same_the_same_but_in_the_last_digits_or_flown_otherwise(tmp_path) -> None:
    before = _csv(tmp_path / "before.csv", BEFORE)
    after = _csv(tmp_path / "after.csv", "b1,done,r1,1.0,2,100.5,0.9,10,50,9.9,\n"  # wall time only
                                         "b2,done,r1,2,2,200.26,0.8,12,50,2.9,\n"  # energy's last digits
                                         "b3,done,r2,1,2,300.0,0.72,11,40,4.0,\n"  # another share in zone
                                         "b4,failed,r2,1,3,,,,,1.0,boom\n")  # not finished: not counted
    assert compare(before, after) == {"same": 1, "last_digits": 1, "otherwise": 1}
    assert main([str(before), str(before)]) == 0


def test_where_picks_the_twins_of_a_batch_made_again_from_part_of_a_grid(tmp_path, capsys) -> None:
    before = _csv(tmp_path / "before.csv", BEFORE)
    after = _csv(tmp_path / "after.csv", "b3,done,r2,1,300.0,0.7,11,40,4.0,\n",
                 head="key,state,route,seed,energy_j,in_zone_share,replans,slots,wall_s,error\n")
    with pytest.raises(InputFileError, match="2 with them; narrow them with --where"):
        compare(before, after)  # no team.uavs in AFTER: two twins
    assert compare(before, after, {"team.uavs": "2.0"}) == {"same": 1, "last_digits": 0, "otherwise": 0}
    assert main([str(before), str(after), "--where", "team.uavs=3"]) == 0
    assert "of 1 runs: 0 the same, 0 the same but in the last digits, 1 flew otherwise" in capsys.readouterr().out


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys) -> None:
    before = _csv(tmp_path / "before.csv", BEFORE)
    assert main([str(tmp_path / "missing.csv"), str(before)]) == 2
    assert main([str(before), str(before), "--where", "speed=3"]) == 2
    assert main([str(before), str(_csv(tmp_path / "lone.csv", "b1,done,r9,1,2,1,1,1,1,1,\n"))]) == 2
    assert main([str(before), str(_csv(tmp_path / "plain.csv", "x\n", head="a,b\n"))]) == 2
    errors = capsys.readouterr().err.splitlines()
    assert len(errors) == 4 and all(e.startswith("batch_diff: error: ") for e in errors)
    assert "missing.csv: cannot read it" in errors[0] and "--where speed: no such label column" in errors[1]
    assert "has no run with those labels" in errors[2] and "no 'key' and 'state' columns" in errors[3]
