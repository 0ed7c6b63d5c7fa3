"""Checks of the seed paper's numbers in headform_lab/data: parsing, internal consistency, physics.

Every check recomputes something from the transcribed numbers that a transcription error
would break (printed % errors, Table 10 bounds, run-to-table mapping, mass scaling, rigid-body
kinematics, mesh topology). The few inconsistencies of the paper itself are asserted
explicitly, so that "fixing" a CSV value without updating data/README.md fails a test.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from headform.params import (
    GRAVITY_M_PER_S2,
    HeadformParams,
    InvalidParameterError,
    check_mooney_rivlin_stable,
    preset,
)
from headform_lab import seed_data as sd

HEADFORMS = ("adult", "child")


def _pct(new: float, ref: float) -> float:
    return 100.0 * (new - ref) / ref


# --- every shipped file ----------------------------------------------------------------------


def test_every_data_file_parses_and_names_its_source() -> None:
    kinds = {
        "table1_requirements.csv": sd._REQUIREMENT_KINDS,
        "table3_adult_matrix.csv": sd._MATRIX_KINDS,
        "table4_child_matrix.csv": sd._MATRIX_KINDS,
        "table5_lab_drops.csv": sd._LAB_DROP_KINDS,
        "table6_mass.csv": sd._RESULT_KINDS[6],
        "table7_diameter.csv": sd._RESULT_KINDS[7],
        "table8_cg.csv": sd._RESULT_KINDS[8],
        "table9_accelerometer.csv": sd._RESULT_KINDS[9],
        "table10_summary.csv": sd._SUMMARY_KINDS,
        "seed_constants.csv": sd._CONSTANT_KINDS,
    }
    assert sorted(kinds) == sorted(sd.data_files())
    for filename, file_kinds in kinds.items():
        table = sd.shipped_table(filename, file_kinds)
        assert table.source, f"{filename} has no '# source:' line"
        assert "MADYMO Modeling of the IHRA Head-form Impactor" in table.source[0]
        if filename.startswith("table"):
            number = filename.removeprefix("table").split("_")[0]
            assert any(f"Table {number} " in line for line in table.source), filename


def test_requirements_table1() -> None:
    adult, child = sd.requirements("adult"), sd.requirements("child")
    assert (adult.mass_kg, child.mass_kg) == (4.5, 3.5)
    assert adult.mass_tolerance_kg == child.mass_tolerance_kg == 0.1
    assert adult.diameter_m == child.diameter_m == 0.165
    assert adult.diameter_tolerance_m == 0.001
    assert adult.cg_offset_max_m == adult.accel_offset_max_m == 0.01
    assert (adult.cert_peak_min_g, adult.cert_peak_max_g) == (225.0, 275.0)
    assert (child.cert_peak_min_g, child.cert_peak_max_g) == (245.0, 300.0)
    with pytest.raises(InvalidParameterError, match="'headform'"):
        sd.requirements("teenager")


def test_presets_agree_with_table1_and_seed_constants() -> None:
    constants = sd.seed_constants()
    for headform in HEADFORMS:
        req = sd.requirements(headform)
        params = preset(headform)
        assert params.mass_kg == req.mass_kg
        assert params.diameter_m == req.diameter_m
    defaults = HeadformParams()
    assert defaults.skin_c10_pa == constants["skin_c10_adjusted_pa"].value
    assert defaults.skin_c01_pa == constants["skin_c01_adjusted_pa"].value
    lo = constants["friction_coefficient_min"].value
    hi = constants["friction_coefficient_max"].value
    assert defaults.friction_coefficient == pytest.approx(0.5 * (lo + hi))
    assert constants["gravity_m_per_s2"].value == GRAVITY_M_PER_S2


# --- Tables 3 and 4 --------------------------------------------------------------------------


@pytest.mark.parametrize("headform", HEADFORMS)
def test_matrix_structure_and_tolerances(headform: str) -> None:
    req = sd.requirements(headform)
    runs = sd.sensitivity_matrix(headform)
    assert [r.test_no for r in runs] == list(range(1, 35))
    nominal = (req.mass_kg, req.diameter_m, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    key = [(r.mass_kg, r.diameter_m, r.cg_offset_m, r.accel_offset_m) for r in runs]
    assert key[2] == key[7] == nominal, "runs 3 and 8 are the nominal headform"
    # each block varies one parameter only
    assert all(r.diameter_m == req.diameter_m for r in runs[:5])
    assert [r.mass_kg for r in runs[:5]] == pytest.approx(req.mass_kg + np.linspace(-0.1, 0.1, 5))
    assert all(r.mass_kg == req.mass_kg for r in runs[5:])
    assert [r.diameter_m for r in runs[5:10]] == pytest.approx(np.linspace(0.164, 0.166, 5))
    assert all(r.accel_offset_m == (0.0, 0.0, 0.0) for r in runs[:22])
    assert all(r.cg_offset_m == (0.0, 0.0, 0.0) for r in runs[:10])
    assert len({r.cg_offset_m for r in runs[22:]}) == 1, "runs 23-34 share the actual CG"
    for r in runs:
        assert abs(r.mass_kg - req.mass_kg) <= req.mass_tolerance_kg + 1e-12
        assert abs(r.diameter_m - req.diameter_m) <= req.diameter_tolerance_m + 1e-12
        # Table 1 prints '<10 mm' but the matrix uses exactly 10 mm: the bound is inclusive
        assert math.dist(r.cg_offset_m, (0, 0, 0)) <= req.cg_offset_max_m + 1e-12
        assert math.dist(r.accel_offset_m, (0, 0, 0)) <= req.accel_offset_max_m + 1e-12


def test_child_matrix_differs_from_adult_only_in_mass_and_actual_cg() -> None:
    adult, child = sd.sensitivity_matrix("adult"), sd.sensitivity_matrix("child")
    for a, c in zip(adult, child, strict=True):
        assert c.mass_kg == pytest.approx(a.mass_kg - 1.0)
        assert (c.diameter_m, c.accel_offset_m) == (a.diameter_m, a.accel_offset_m)
        if a.test_no <= 22:
            assert c.cg_offset_m == a.cg_offset_m
        else:
            assert c.cg_offset_m != a.cg_offset_m
    assert adult[28].cg_offset_m == (0.0043, -0.0004, 0.00055), "run 29 ('4 3' in the OCR)"
    assert child[22].cg_offset_m == (0.0033, 0.0005, -0.0025)


# --- Table 5 ---------------------------------------------------------------------------------


def test_table5_printed_errors_match_recomputed() -> None:
    drops = sd.lab_drops()
    assert [d.drop_height_m for d in drops] == [0.376, 0.5, 0.88, 0.95]
    mismatches = []
    for d in drops:
        if abs(round(d.peak_error_recomputed_pct, 1) - d.peak_error_pct) > 1e-9:
            mismatches.append((d.drop_height_m, "peak"))
        if abs(round(d.hic_error_recomputed_pct, 1) - d.hic_error_pct) > 1e-9:
            mismatches.append((d.drop_height_m, "hic"))
    assert mismatches == [], "all eight printed % errors are 100 (lab - MADYMO) / lab"
    # the paper's text: peak errors positive, HIC errors negative, peaks within 9 %
    assert all(d.peak_error_pct > 0 > d.hic_error_pct for d in drops)
    assert max(d.peak_error_pct for d in drops) < 9.0
    assert sum(abs(d.hic_error_pct) <= 10.0 for d in drops) == 3


def test_table5_grows_with_drop_height_and_376mm_is_in_corridor() -> None:
    drops = sd.lab_drops()
    for name in ("madymo_peak_g", "lab_peak_g", "madymo_hic", "lab_hic"):
        values = np.array([getattr(d, name) for d in drops])
        assert np.all(np.diff(values) > 0), name
    req = sd.requirements("adult")
    cert = drops[0]
    assert cert.drop_height_m == sd.seed_constant("certification_drop_height_m")
    assert req.cert_peak_min_g <= cert.lab_peak_g <= req.cert_peak_max_g
    assert req.cert_peak_min_g <= cert.madymo_peak_g <= req.cert_peak_max_g
    # peak ~ v^p with v = sqrt(2 g H): p between a linear spring (1) and Hertz (6/5) +- scatter
    heights = np.array([d.drop_height_m for d in drops])
    for name in ("madymo_peak_g", "lab_peak_g"):
        peaks = np.array([getattr(d, name) for d in drops])
        exponent_v = 2.0 * np.polyfit(np.log(heights), np.log(peaks), 1)[0]
        assert 1.0 < exponent_v < 1.35, (name, exponent_v)


# --- Tables 6 to 9 ---------------------------------------------------------------------------


@pytest.mark.parametrize("headform", HEADFORMS)
def test_results_map_onto_the_test_matrix(headform: str) -> None:
    expected = {
        6: [(1,), (2,), (3, 8), (4,), (5,)],
        7: [(6,), (7,), (3, 8), (9,), (10,)],
        8: [(3, 8), *[(n,) for n in range(11, 23)]],
        9: [(), *[(n,) for n in range(23, 35)]],
    }
    covered: set[int] = set()
    for table, runs in expected.items():
        results = sd.madymo_results(table, headform)
        assert [r.s_no for r in results] == list(range(1, len(runs) + 1))
        assert [r.matrix_test_nos for r in results] == runs
        covered.update(n for r in results for n in r.matrix_test_nos)
    assert covered == set(range(1, 35))


def test_nominal_rows_agree_across_tables_6_7_8() -> None:
    for headform in HEADFORMS:
        nominal = {
            (r.peak_accel_g, r.hic)
            for table in (6, 7, 8)
            for r in sd.madymo_results(table, headform)
            if r.matrix_test_nos == (3, 8)
        }
        assert len(nominal) == 1, headform
    assert nominal == {(256.6, 1025.1)}


def test_all_madymo_peaks_are_inside_the_certification_corridor() -> None:
    for headform in HEADFORMS:
        req = sd.requirements(headform)
        peaks = [
            r.peak_accel_g for t in sd.SENSITIVITY_TABLES for r in sd.madymo_results(t, headform)
        ]
        assert req.cert_peak_min_g < min(peaks) and max(peaks) < req.cert_peak_max_g
    child_cert = sd.seed_constant("madymo_child_certification_peak_g")
    child = sd.requirements("child")
    assert child.cert_peak_min_g < child_cert < child.cert_peak_max_g


def test_trends_mass_and_diameter_lower_the_response() -> None:
    for headform in HEADFORMS:
        for table in (6, 7):
            results = sd.madymo_results(table, headform)
            assert np.all(np.diff([r.peak_accel_g for r in results]) < 0)
            assert np.all(np.diff([r.hic for r in results]) < 0)


def test_mass_scaling_is_hertzian_and_explains_child_versus_adult() -> None:
    """Peak ~ m^-2/5 (Hertz contact: a ~ m^-0.4 at fixed speed); HIC ~ m^-1/2 from Table 6.

    The same exponents, fitted on the adult rows alone, predict the child's nominal peak and
    HIC from the adult's: the paper's own explanation (same skin, different mass).
    """
    exponents = {}
    for headform in HEADFORMS:
        res = sd.madymo_results(6, headform)
        log_m = np.log([r.mass_kg for r in res])
        peak_exp = np.polyfit(log_m, np.log([r.peak_accel_g for r in res]), 1)[0]
        hic_exp = np.polyfit(log_m, np.log([r.hic for r in res]), 1)[0]
        assert peak_exp == pytest.approx(-0.4, abs=0.02), (headform, peak_exp)
        assert hic_exp == pytest.approx(-0.5, abs=0.03), (headform, hic_exp)
        exponents[headform] = (peak_exp, hic_exp)
    adult = sd.madymo_results(6, "adult")[2]
    child = sd.madymo_results(6, "child")[2]
    ratio = child.mass_kg / adult.mass_kg
    peak_exp, hic_exp = exponents["adult"]
    assert child.peak_accel_g == pytest.approx(adult.peak_accel_g * ratio**peak_exp, rel=0.005)
    assert child.hic == pytest.approx(adult.hic * ratio**hic_exp, rel=0.01)


def test_table8_symmetry() -> None:
    for headform in HEADFORMS:
        r = sd.madymo_results(8, headform)
        assert {(x.peak_accel_g, x.hic) for x in r[:5]} == {(r[0].peak_accel_g, r[0].hic)}
        for plus, minus in ((5, 7), (6, 8), (9, 11), (10, 12)):  # +-y, +-x rows
            assert r[plus].peak_accel_g == pytest.approx(r[minus].peak_accel_g, abs=0.11)
            assert r[plus].hic == pytest.approx(r[minus].hic, rel=5e-4)


def test_table9_rigid_body_lever_arms() -> None:
    """Rigid body: an accelerometer offset r_a changes the measured vertical acceleration by
    (m/I) (cg x r_a)-type terms: d(a)/a = -(m/I) (x_cg x_a + y_cg y_a). The ratio of the x to
    the y effect is therefore x_cg / y_cg, independent of the unknown inertia I.

    The child data obey this (ratio 6.6 expected). The adult data do not: with the printed
    y_cg = -0.4 mm the ratio should be 10.75, the table gives about 1.1, i.e. |y_cg| ~ 4 mm.
    This is reported in data/README.md as a suspected misprint; the CSV keeps -0.4 mm.
    """
    ratios = {}
    for headform in HEADFORMS:
        r = sd.madymo_results(9, headform)
        base = r[0].peak_accel_g
        x_effect = _pct(r[12].peak_accel_g, base) - _pct(r[10].peak_accel_g, base)  # -10 - +10
        y_effect = _pct(r[8].peak_accel_g, base) - _pct(r[6].peak_accel_g, base)
        x_cg, y_cg, _ = r[0].cg_offset_m
        # signs: d(a) ~ -x_cg x_a and -y_cg y_a
        assert np.sign(x_effect) == np.sign(x_cg) and np.sign(y_effect) == np.sign(y_cg)
        ratios[headform] = (x_effect / y_effect, x_cg / y_cg)
        # implied pitch inertia from the x effect: I = m x_cg dx / (d(a)/a)
        implied_inertia = r[0].mass_kg * x_cg * 0.02 / (x_effect / 100.0)
        assert 0.005 < implied_inertia < 0.03, (headform, implied_inertia)
    measured, expected = ratios["child"]
    assert measured == pytest.approx(expected, rel=0.15)
    measured, expected = ratios["adult"]
    assert abs(measured) < abs(expected) / 5.0, "adult y_cg inconsistency disappeared?"


# --- Table 10 --------------------------------------------------------------------------------


def _table10_change(parameter: str, axis: str, headform: str, quantity: str) -> float:
    """Largest |% change| of one result for the Table 10 step, from Tables 6-9."""
    attr = "peak_accel_g" if quantity == "peak_accel" else "hic"
    if parameter in ("mass", "diameter"):
        values = [
            getattr(r, attr) for r in sd.madymo_results(6 if parameter == "mass" else 7, headform)
        ]
        # rows two apart are one 0.1 kg (or 1 mm) step apart
        return max(abs(_pct(values[i + 2], values[i])) for i in range(3))
    results = sd.madymo_results(8 if parameter == "cg" else 9, headform)
    base = getattr(results[0], attr)
    rows = {"z": (2, 4), "y": (6, 8), "x": (10, 12)}[axis]  # +10 mm, -10 mm
    return max(abs(_pct(getattr(results[i], attr), base)) for i in rows)


def test_table10_bounds_hold_for_tables_6_to_9() -> None:
    bounds = sd.summary_bounds()
    assert len(bounds) == 32
    assert {(b.parameter, b.axis) for b in bounds} == {
        ("mass", ""),
        ("diameter", ""),
        *((p, a) for p in ("cg", "accelerometer") for a in "xyz"),
    }
    for b in bounds:
        change = _table10_change(b.parameter, b.axis, b.headform, b.quantity)
        if b.relation == "<":
            assert change < b.bound_pct, (b, change)
        else:
            assert b.bound_pct == 0.0 and round(change) == 0, (b, change)
    # the tightest stated bound is met with little margin: cg 10 mm in x, adult peak 0.99 %
    assert _table10_change("cg", "x", "adult", "peak_accel") == pytest.approx(0.99, abs=0.01)


def test_parse_bound() -> None:
    assert sd.parse_bound("<1%") == ("<", 1.0)
    assert sd.parse_bound("< 1 %") == ("<", 1.0)
    assert sd.parse_bound("0%") == ("=", 0.0)
    for bad in ("1", "<x%", ">1%", ""):
        with pytest.raises(ValueError, match="bound"):
            sd.parse_bound(bad)


# --- seed constants --------------------------------------------------------------------------


def test_friction_measurement_consistency() -> None:
    c = {name: k.value for name, k in sd.seed_constants().items()}
    assert c["friction_test_mass_kg"] * c["gravity_m_per_s2"] == pytest.approx(
        c["friction_normal_force_n"], abs=0.006
    )
    recomputed = {
        "friction_coefficient_min": c["friction_force_min_n"] / c["friction_normal_force_n"],
        "friction_coefficient_max": c["friction_force_max_n"] / c["friction_normal_force_n"],
    }
    inconsistent = {n for n, mu in recomputed.items() if abs(mu - c[n]) > 0.01}
    assert recomputed["friction_coefficient_max"] == pytest.approx(0.453, abs=0.001)
    assert inconsistent == {"friction_coefficient_max"}, "documented in data/README.md"


def test_mesh_counts_are_consistent() -> None:
    """Plate: 17 x 17 quads on 18 x 18 nodes. Skin: an open hemispherical quad surface with F
    faces and B rim edges has V = F + 1 + B/2 nodes (Euler characteristic 1); L layers of hexes
    give 600 = L F and 963 = (L + 1) V. Only L = 2 fits, with F = 300, V = 321, B = 40, and the
    rim edge (equator / 40) and face size are close to the stated 12 mm."""
    c = {name: k.value for name, k in sd.seed_constants().items()}
    n = math.isqrt(int(c["plate_mesh_elements"]))
    assert n * n == c["plate_mesh_elements"] and (n + 1) ** 2 == c["plate_mesh_nodes"]
    fits = []
    for layers in range(1, 6):
        faces = c["skin_mesh_elements"] / layers
        nodes = c["skin_mesh_nodes"] / (layers + 1)
        rim = 2.0 * (nodes - faces - 1.0)
        if faces.is_integer() and nodes.is_integer() and rim > 0 and rim.is_integer():
            fits.append((layers, int(faces), int(nodes), int(rim)))
    assert fits == [(2, 300, 321, 40)]
    radius = 0.5 * sd.requirements("adult").diameter_m
    edge = c["skin_mesh_edge_length_m"]
    assert 2.0 * math.pi * radius / 40 == pytest.approx(edge, rel=0.15)
    assert math.sqrt(2.0 * math.pi * radius**2 / 300) == pytest.approx(edge, rel=0.15)


def test_material_constants() -> None:
    c = {name: k.value for name, k in sd.seed_constants().items()}
    derived = (c["skin_c10_derived_pa"], c["skin_c01_derived_pa"])
    adjusted = (c["skin_c10_adjusted_pa"], c["skin_c01_adjusted_pa"])
    assert 2.0 * sum(derived) == 0.0, "derived A, B give a zero initial shear modulus"
    with pytest.raises(InvalidParameterError):
        check_mooney_rivlin_stable(*derived)
    check_mooney_rivlin_stable(*adjusted)
    assert min(adjusted) > 0.0, "MADYMO needs positive A and B"
    assert c["madymo_hic_window_s"] == 0.036
    assert c["simulation_drop_height_m"] < c["certification_drop_height_m"]


def test_unknown_names_are_rejected() -> None:
    with pytest.raises(KeyError, match="no seed constant 'nope'"):
        sd.seed_constant("nope")
    with pytest.raises(InvalidParameterError, match="'table'"):
        sd.madymo_results(5, "adult")
    with pytest.raises(InvalidParameterError, match="'headform'"):
        sd.madymo_results(6, "dog")


# --- malformed files -------------------------------------------------------------------------

KINDS = {"name": str, "value_m": float, "count": int}


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "broken.csv"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ("# source: x\nname,value_m,count\na,1.0,2\nb,2.0\n", 4, "expected 3 columns, found 2"),
        ("# source: x\nname,value_m,count\na,1.0,2,9\n", 3, "expected 3 columns, found 4"),
        (
            "# source: x\nname,value_m,count\n\na,abc,2\n",
            4,
            "'value_m': 'abc' is not a valid float",
        ),
        ("name,value_m,count\na,1.0,2.5\n", 2, "'count': '2.5' is not a valid int"),
        ("name,value_m,count\na,,2\n", 2, "'value_m': '' is not a valid float"),
        ("name,value_m,count\na,inf,2\n", 2, "is not finite"),
        ("# source: x\na,1.0,2\n", 2, "missing or wrong header"),
        ("# source: x\nname,value_mm,count\na,1.0,2\n", 2, "missing or wrong header"),
        ("# source: x\n# only comments\n", 2, "no header row"),
        ("", 0, "no header row"),
        ("name,value_m,count\n", 1, "header but no data rows"),
    ],
)
def test_malformed_file_names_file_and_line(
    tmp_path: Path, text: str, line: int, message: str
) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(sd.DataFileError, match=message) as info:
        sd.read_table(path, KINDS)
    assert isinstance(info.value, ValueError)
    assert str(info.value).startswith(f"{path}:{line}: ")
    assert info.value.line == line


def test_good_file_and_quoted_fields(tmp_path: Path) -> None:
    path = _write(tmp_path, '# source: test\nname,value_m,count\n"a, b",1.5e-3,2\n\nc,-2,0\n')
    table = sd.read_table(path, KINDS)
    assert table.source == ("test",)
    assert table.rows[0] == {"name": "a, b", "value_m": 0.0015, "count": 2}
    assert table.lines == (3, 5)
    assert table.column("value_m").tolist() == [0.0015, -2.0]
    with pytest.raises(KeyError, match="no column"):
        table.column("mass_kg")


def test_bad_bound_and_duplicate_constant_name_the_line(tmp_path: Path) -> None:
    header = "parameter,axis,variation_as_printed,headform,quantity,bound\n"
    path = _write(tmp_path, header + "mass,,x,adult,hic,<2%\nmass,,x,child,hic,about 2\n")
    with pytest.raises(sd.DataFileError, match=r"broken\.csv:3: bound 'about 2'"):
        sd.summary_bounds(path)
    header = "name,value,unit,section,note\n"
    path = _write(tmp_path, header + "a_m,1,m,s,n\nb_m,2,m,s,n\na_m,3,m,s,n\n")
    with pytest.raises(sd.DataFileError, match=r"broken\.csv:4: duplicate constant 'a_m'"):
        sd.seed_constants(path)
