import pytest
from helpers import LEGACY_LINE

from relopush_env.errors import ScenarioError
from relopush_env.scenario import load_scenarios, parse_legacy_line, read_legacy_file


def test_legacy_line_assignment_and_exponents():
    sc = parse_legacy_line(LEGACY_LINE, "t#0")
    assert sc.ids == ("b1", "b2")
    assert sc.goal_of("b1").pose == (0.6, 4.6, 0.0)
    assert sc.goal_of("b2").pose == (3.0, 1.0, 0.5)
    assert sc.box("b2").pose.yaw == pytest.approx(1.02e-6)


@pytest.mark.parametrize(
    ("line", "pattern"),
    [
        ("", "empty line"),
        ("mo:b1,1,2,0,4!robot:0,0,0!goal:d1,1,1,0,4", "expected sections"),
        (LEGACY_LINE.replace("b1,1.0,2.0,0.1,4", "b1,1.0,2.0,4"), "expected 5 comma-separated fields"),
        (LEGACY_LINE.replace("2.5,3.0", "2.5,abc"), "mo 'b2': expected a number, got 'abc'"),
        (LEGACY_LINE.replace("b1,d2;b2,d1", "b1,d2;b2,d9"), "no goal named 'd9'"),
        (LEGACY_LINE.replace("b1,d2;b2,d1", "b1,d2;b2,d2"), "assigned twice"),
        (LEGACY_LINE.replace("b1,d2;b2,d1", "b1,d2"), "object 'b2' has no goal"),
        (LEGACY_LINE.replace("0.1,4;", "0.1,3;"), "4 pushing sides"),
        (LEGACY_LINE.replace("robot:0.5,0.4,0", "robot:0.5,0.4"), "robot: expected x,y,yaw"),
        (LEGACY_LINE.replace("2.5,3.0", "2.5,inf"), "finite"),
        (LEGACY_LINE.replace("2.5,3.0", "2.5," + "1" * 400), r"mo 'b2': expected a finite number, got '1111"),
        (
            LEGACY_LINE.replace("2.5,3.0", "2.5,-2e6"),
            r"mo 'b2': expected a number of magnitude at most 1e\+06, got '-2e6'",
        ),
    ],
)
def test_legacy_errors_are_named(line, pattern):
    with pytest.raises(ScenarioError, match=pattern):
        parse_legacy_line(line, "t#0")


def test_empty_legacy_files_are_errors(tmp_path):
    for text in ("", "\n\n  \n"):
        f = tmp_path / "empty.txt"
        f.write_text(text)
        with pytest.raises(ScenarioError, match=r"empty\.txt: holds no instance \(the file is empty\)"):
            load_scenarios(str(f))
        with pytest.raises(ScenarioError, match="holds no instance"):
            read_legacy_file(f)
        with pytest.raises(ScenarioError, match=r"no instance #0 \(there are none\)"):
            load_scenarios(f"{f}#0")
