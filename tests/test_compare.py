"""`fwmav compare` (tools.analysis.compare.main) on result folders written here, as a run writes them."""

import io

import numpy as np
import pytest

from fwmav.tools.analysis.compare import CompareError, compare, load_result, main

COLUMNS = ["time", "plant.r3", "plant.v3", "controller.u"]


def flight(n=201, step=0.0005):
    """A small result table: time and three smooth variables."""
    t = np.arange(n) * step
    return np.column_stack((t, 0.1 * np.sin(20 * t), 2.0 * np.cos(20 * t), 1.0 + t))


def folder(tmp_path, name, data=None, columns=COLUMNS):
    out = tmp_path / name
    out.mkdir()
    np.savetxt(
        out / "result.csv",
        flight() if data is None else data,
        delimiter=",",
        header=",".join(columns),
        comments="",
        fmt="%.17g",
    )
    return out


def raw(tmp_path, name, text):
    out = tmp_path / name
    out.mkdir()
    (out / "result.csv").write_text(text)
    return out


def run(a, b, **options):
    out, err = io.StringIO(), io.StringIO()
    code = main(a, b, out=out, err=err, **options)
    return code, out.getvalue(), err.getvalue()


def test_identical_folders_pass_with_the_report_of_the_cli(tmp_path):
    a = folder(tmp_path, "a")
    code, out, err = run(a, a)
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[0] == (
        f"3 variables over 201 common instants; largest differences (absolute, relative to the range in {a}):"
    )
    assert len(lines) == 4 and all(line.split()[1:] == ["0", "0"] for line in lines[1:])
    assert run(a, a, show=1)[1].count("\n") == 2
    report, rows = compare(a, a)
    assert rows == 201 and [name for name, _, _ in report] == COLUMNS[1:]
    columns, data = load_result(a)
    assert columns == COLUMNS and data.shape == (201, 4) and np.array_equal(data, flight())


def test_a_difference_above_the_tolerance_fails_and_below_passes(tmp_path):
    data = flight()
    a = folder(tmp_path, "a", data)
    changed = data.copy()
    changed[100, 1] += 0.001  # 1 % of plant.r3's range of 0.1
    b = folder(tmp_path, "b", changed)
    code, out, err = run(a, b)
    assert code == 1
    assert out.splitlines()[1].split()[0] == "plant.r3"
    assert "fwmav: plant.r3 differs by 0.01 of its range, above 1e-09" in err
    code, _, err = run(a, b, tolerance=0.02)
    assert code == 0 and err == ""
    assert run(a, b, tolerance=0.0099)[0] == 1
    assert run(a, b, tolerance=0)[0] == 1


def test_nan_in_one_folder_fails(tmp_path):
    data = flight()
    a = folder(tmp_path, "a", data)
    diverged = data.copy()
    diverged[150:, 1:] = np.nan  # a flight that went NaN at t = 0.075 s
    b = folder(tmp_path, "b", diverged)
    code, out, err = run(a, b)
    assert code == 1
    assert out.splitlines()[1].split()[1:] == ["inf", "inf"]
    assert f"is NaN in {b / 'result.csv'} and not in {a / 'result.csv'} at 51 instants" in err
    assert "t=0.075 s" in err and "2 more variables above it" in err
    assert run(a, b, tolerance=1e6)[0] == 1  # no tolerance lets NaN through
    code, _, err = run(b, a)  # and the other way round
    assert code == 1 and f"is NaN in {b / 'result.csv'} and not in {a / 'result.csv'}" in err
    assert dict((n, r) for n, _, r in compare(a, b)[0])["plant.r3"] == np.inf


def test_nan_in_both_folders_at_different_instants_fails(tmp_path):
    data = flight()
    one, other = data.copy(), data.copy()
    one[10, 2] = np.nan
    other[11, 2] = np.nan
    code, _, err = run(folder(tmp_path, "a", one), folder(tmp_path, "b", other))
    assert code == 1 and "plant.v3 is NaN in" in err and "at 1 instants, the first t=0.005 s" in err


def test_nan_and_inf_at_the_same_instants_in_both_folders_pass(tmp_path):
    data = flight()
    data[150:, 1] = np.nan
    data[120, 2] = np.inf
    data[121, 2] = -np.inf
    a, b = folder(tmp_path, "a", data), folder(tmp_path, "b", data)
    code, out, err = run(a, b)
    assert code == 0 and err == ""
    assert "3 variables over 201 common instants" in out


def test_inf_against_a_number_or_the_other_inf_fails(tmp_path):
    data = flight()
    a = folder(tmp_path, "a", data)
    changed = data.copy()
    changed[120, 2] = np.inf
    code, _, err = run(a, folder(tmp_path, "b", changed))
    assert code == 1 and "plant.v3 is" in err and f"and inf in {tmp_path / 'b' / 'result.csv'}" in err
    data[120, 2] = -np.inf
    code, _, err = run(folder(tmp_path, "c", data), folder(tmp_path, "d", changed))
    assert code == 1 and "plant.v3 is -inf in" in err


def test_a_variable_constant_in_a_that_differs_fails(tmp_path):
    data = flight()
    data[:, 3] = 1.0
    changed = data.copy()
    changed[5, 3] = 1.5
    code, _, err = run(folder(tmp_path, "a", data), folder(tmp_path, "b", changed))
    assert code == 1 and "controller.u is constant in" in err and "differs by 0.5" in err


def test_folders_with_no_shared_variable_fail_naming_both(tmp_path):
    a = folder(tmp_path, "a")
    b = folder(tmp_path, "b", columns=["time", "x.p", "x.q", "x.s"])
    with pytest.raises(CompareError) as error:
        run(a, b)
    message = str(error.value)
    assert str(a / "result.csv") in message and str(b / "result.csv") in message
    assert "share no variable" in message and "x.p" in message and "plant.r3" in message
    with pytest.raises(CompareError, match="share no variable"):
        compare(a, b)


def test_unequal_lengths_fail_unless_common_times(tmp_path):
    data = flight()
    a = folder(tmp_path, "a", data)
    short = folder(tmp_path, "short", data[:150])
    code, out, err = run(a, short)
    assert code == 1
    assert "3 variables over 150 common instants" in out
    assert (
        f"fwmav: the instants differ: {a / 'result.csv'} has 201 (0 to 0.1 s), "
        f"{short / 'result.csv'} has 150 (0 to 0.0745 s), 150 in common; "
        "--common-times compares only those"
    ) in err
    assert run(short, a)[0] == 1
    code, out, err = run(a, short, common_times=True)
    assert code == 0 and err == "" and "over 150 common instants" in out
    late = folder(tmp_path, "late", data[1:])  # libcosim's first row is after one step
    assert run(a, late)[0] == 1 and run(a, late, common_times=True)[0] == 0
    assert compare(a, late)[1] == 200  # the library keeps its common-times default
    with pytest.raises(CompareError, match="the instants differ"):
        compare(a, late, common_times=False)


def test_same_length_at_other_instants_fails_and_no_common_instant_is_an_error(tmp_path):
    data = flight()
    a = folder(tmp_path, "a", data)
    other = data.copy()
    other[:, 0] *= 2  # every other instant of a, over twice the time
    code, _, err = run(a, folder(tmp_path, "b", other))
    assert code == 1 and "the instants differ" in err and "101 in common" in err
    later = data.copy()
    later[:, 0] += 1.0
    with pytest.raises(CompareError, match="share no time instant"):
        run(a, folder(tmp_path, "c", later), common_times=True)


@pytest.mark.parametrize("tolerance", [float("nan"), float("inf"), -1.0, "nan", "-inf", "abc"])
def test_a_tolerance_that_is_not_finite_and_non_negative_is_refused(tmp_path, tolerance):
    a = folder(tmp_path, "a")
    with pytest.raises(CompareError, match="--tolerance") as error:
        run(a, a, tolerance=tolerance)
    assert "finite number >= 0" in str(error.value) or "not a number" in str(error.value)


def test_a_negative_show_is_refused(tmp_path):
    a = folder(tmp_path, "a")
    with pytest.raises(CompareError, match="--show -1"):
        run(a, a, show=-1)


GOOD = "time,plant.r3,plant.v3\n0,1,2\n0.0005,1.5,2.5\n0.001,2,3\n"


@pytest.mark.parametrize(
    "line, message",
    [
        ("0.0005,1.5", "line 3: 2 values, the header has 3 columns"),
        ("0.0005,1.5,2.5,9", "line 3: 4 values, the header has 3 columns"),
        ("0.0005,,2.5", "line 3: no value in column 'plant.r3'"),
        ("0.0005,1.5,abc", "line 3: 'abc' in column 'plant.v3' is not a number"),
        ("0.0005,1_5,2.5", "line 3: '1_5' in column 'plant.r3' is not a number"),
        ("", "line 3: empty line"),
        ("nan,1.5,2.5", "line 3: time is nan"),
        ("0,1.5,2.5", "line 3: time 0.0 does not increase (the row before has 0.0)"),
    ],
)
def test_a_malformed_row_is_refused_naming_the_file_and_the_line(tmp_path, line, message):
    lines = GOOD.splitlines()
    lines[2] = line
    bad = raw(tmp_path, "bad", "\n".join(lines) + "\n")
    good = raw(tmp_path, "good", GOOD)
    for a, b in ((good, bad), (bad, good)):
        with pytest.raises(CompareError) as error:
            run(a, b)
        assert str(error.value) == f"{bad / 'result.csv'}: {message}"
    with pytest.raises(ValueError, match="line 3"):
        load_result(bad)


def test_a_well_formed_file_with_crlf_and_without_a_last_newline_is_read(tmp_path):
    a = raw(tmp_path, "a", GOOD.replace("\n", "\r\n").rstrip())
    columns, data = load_result(a)
    assert columns == ["time", "plant.r3", "plant.v3"] and data.shape == (3, 3)
    assert run(a, raw(tmp_path, "b", GOOD))[0] == 0


@pytest.mark.parametrize(
    "text, message",
    [
        ("time,plant.r3,plant.v3\n", "a header and no rows"),
        ("", "empty file"),
        ("\n\n", "empty file"),
        ("t,plant.r3\n0,1\n", "line 1: the first column is 't', expected 'time'"),
        ("plant.r3,time\n1,0\n", "line 1: the first column is 'plant.r3', expected 'time'"),
        ("time,plant.r3,plant.v3,plant.r3\n0,1,2,3\n", "line 1: column 'plant.r3' appears twice (columns 2 and 4)"),
        ("time,plant.r3,,plant.v3\n0,1,2,3\n", "line 1: column 3 has no name"),
    ],
)
def test_a_file_without_a_valid_header_and_rows_is_refused_naming_it(tmp_path, text, message):
    bad = raw(tmp_path, "bad", text)
    with pytest.raises(CompareError) as error:
        run(raw(tmp_path, "good", GOOD), bad)
    assert str(error.value).startswith(f"{bad / 'result.csv'}: {message}")


def test_a_missing_or_binary_result_is_refused_naming_it(tmp_path):
    good = raw(tmp_path, "good", GOOD)
    with pytest.raises(FileNotFoundError, match="nothing/result.csv: no such file"):
        run(good, tmp_path / "nothing")
    binary = tmp_path / "binary"
    binary.mkdir()
    (binary / "result.csv").write_bytes(b"time,a\n\xff\xfe\n")
    with pytest.raises(CompareError, match="binary/result.csv: not a text file"):
        run(good, binary)
