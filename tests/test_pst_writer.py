"""The PST writer: exact numbers, generated headers, and read(write(case)) == case."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from synergrid.case import SPECS, Case, dumps_pst, parse_pst, read_pst, write_pst

COPIES = Path(__file__).resolve().parent / "data" / "pst"
NAMES = sorted(p.relative_to(COPIES).as_posix().removesuffix(".gz")
               for p in COPIES.glob("*/*.m.gz"))


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def test_awkward_numbers_survive_bit_for_bit():
    rng = np.random.default_rng(20240611)
    awkward = [0.1 + 0.2, 1 / 3, 2 / 3, 1e-300, 5e-324, 1.7976931348623157e308, 1e22,
               123456789012345678.0, -0.0, 0.0, -1.5e-7, 2.0 ** 53 + 2, 9999.0]
    mac = np.vstack([np.arange(23.0) + 1, rng.standard_normal(23) * 10.0 ** rng.integers(-8, 8, 23),
                     (awkward + [3.0] * 23)[:23]])
    case = Case("numbers", tables={"mac_con": mac}, basmva=1 / 7, sys_freq=50.0)
    back = parse_pst(dumps_pst(case))
    assert same_bits(back.tables["mac_con"], mac)  # -0.0 keeps its sign bit too
    assert back.basmva == 1 / 7 and back.sys_freq == 50.0


@pytest.mark.parametrize("name", NAMES)
def test_round_trip_of_every_data_file(name, tmp_path):
    case = read_pst(COPIES / f"{name}.gz")
    for suffix in (".m", ".m.gz"):
        path = tmp_path / f"case{suffix}"
        write_pst(case, path)
        back = read_pst(path)
        assert back == case
        for table, array in case.tables.items():
            assert same_bits(back.tables[table], array), table


@pytest.mark.parametrize("name", NAMES)
def test_round_trip_of_every_original(name, shared_dir):
    case = read_pst(shared_dir / "refs" / "pst-data" / name)
    assert parse_pst(dumps_pst(case)) == case


def test_headers_come_from_the_column_declarations():
    case = read_pst(COPIES / "pst3_archive" / "datasmib.m.gz")
    text = dumps_pst(case)
    for table in case.tables:
        spec = SPECS[table]
        assert f"% {table}: {spec.meaning}" in text
        for k, col in enumerate(spec.columns, start=1):
            assert f"%  {k:>3}  {col.name:<10}  {col.unit:<5}  {col.meaning}" in text


def test_extras_and_empty_tables_are_written(tmp_path):
    case = read_pst(COPIES / "pstess_data" / "data50m.m.gz")
    assert case.extra["lmon_con"].tolist() == [[1], [2], [3], [4], [5], [6], [7]]
    np48 = read_pst(COPIES / "pstess_data" / "datanp48.m.gz")
    assert np48.tables["tg_con"].shape == (0, SPECS["tg_con"].width)  # "tg_con = [];"
    text = dumps_pst(np48)
    assert "tg_con = [];" in text
    assert parse_pst(text).tables["tg_con"].shape == (0, SPECS["tg_con"].width)


def test_written_file_is_reproducible(tmp_path):
    case = read_pst(COPIES / "pstess_data" / "d2atra.m.gz")
    write_pst(case, tmp_path / "a.m.gz")
    write_pst(case, tmp_path / "b.m.gz")
    assert (tmp_path / "a.m.gz").read_bytes() == (tmp_path / "b.m.gz").read_bytes()
    assert gzip.decompress((tmp_path / "a.m.gz").read_bytes()).decode() == dumps_pst(case)
