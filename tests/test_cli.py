"""The ``synergrid`` command line: cases, powerflow, demo, and the exit status of bad input."""

from __future__ import annotations

import csv
import gzip
import shutil

import numpy as np
import pytest

from synergrid.cli import main


def test_cases_lists_every_builtin_case(capsys):
    from synergrid import cases

    assert main(["cases"]) == 0
    out = capsys.readouterr().out
    for name in cases.names():
        assert f"\n{name} " in out


def test_powerflow_csv_has_the_reference_columns_and_values(tmp_path, data_dir, capsys):
    src = data_dir / "pst" / "pstess_data" / "d2atra.m.gz"
    case_file = tmp_path / "d2atra.m"
    with gzip.open(src, "rb") as fin, open(case_file, "wb") as fout:
        shutil.copyfileobj(fin, fout)
    out_csv = tmp_path / "lf.csv"
    assert main(["powerflow", str(case_file), "--csv", str(out_csv)]) == 0
    assert "converged" in capsys.readouterr().out
    ref_path = data_dir / "pst_ref" / "twoarea_tra_smpexc_loadflow.csv"
    with open(ref_path) as f:
        ref = list(csv.reader(f))
    with open(out_csv) as f:
        ours = list(csv.reader(f))
    assert ours[0] == ref[0]
    got = np.array(ours[1:], dtype=float)
    want = np.array(ref[1:], dtype=float)
    np.testing.assert_array_equal(got[:, 0], want[:, 0])
    np.testing.assert_allclose(got[:, 1], want[:, 1], atol=1e-6)   # |V| against PST
    np.testing.assert_allclose(got[:, 2], want[:, 2], atol=1e-4)   # angle (deg) against PST


def test_bad_case_file_exits_2_with_file_and_line(tmp_path, capsys):
    bad = tmp_path / "bad.m"
    bad.write_text("bus = [1 1.0 0 0 0 0 0 0 0 1;\n2 1.0 0 0 0 0 0 0 3];\n")
    assert main(["powerflow", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.m:2" in err and "Traceback" not in err


def test_unknown_case_name_exits_2_and_lists_builtin_cases(capsys):
    assert main(["powerflow", "no_such_case"]) == 2
    err = capsys.readouterr().err
    assert "kundur" in err


def test_demo_prints_a_converged_power_flow_for_every_case(tmp_path, capsys):
    from synergrid import cases

    assert main(["demo", "--out", str(tmp_path), "--no-figures"]) == 0
    assert (tmp_path / "J.csv").is_file()
    out = capsys.readouterr().out
    for name in cases.names():
        assert name in out


def test_no_command_prints_help_and_fails(capsys):
    assert main([]) == 1
    out = capsys.readouterr().out
    assert "powerflow" in out and "cases" in out


def test_help_exits_cleanly(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "simulate" in capsys.readouterr().out


def test_a_closed_pipe_ends_quietly():
    """``synergrid powerflow ieee50 | head -1``: no BrokenPipeError traceback on stderr."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "synergrid.cli", "powerflow", "ieee50"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()          # the reader is gone before the first write: every write fails
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 1
    assert "Traceback" not in err and "BrokenPipe" not in err
