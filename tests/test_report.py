"""The report layer (robotadapt.report) on real short simulations.

Scenario outputs are built from closed-loop runs of the SAM controllers (computed torque on
the simple RP model and the Spong-Ortega adaptive law on the thesis's lumped parameters, both
at the Table 4.2 estimate) against a plant, with a payload step. The runs go through
``closed_loop.run`` so that they share the session's compiled loops. Two plants: the RP chain
at the Table 4.1 "True" values (fast core) and the constrained 3R model of the thesis
(``slow``: it compiles for minutes on a small CPU).

Oracles: the report's files are checked with independent readers (the PNG signature and
chunks, ``xml.etree`` for SVG, ``html.parser`` for the page); its numbers against the
``metrics`` passed in; the figure data against closed forms typed from the thesis (eq 2.9 for
the RP model and the lumped parameters, the end-effector position ``(d cos theta1,
d sin theta1)``) and, for the 3R model, against the Lagrangian oracle of ``oracles``; the
thesis figure numbers against the thesis's list of figures (Chapter 4) typed here.
"""

from __future__ import annotations

import base64
import re
import struct
import subprocess
import sys
import time
import zlib
from html.parser import HTMLParser
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

import closed_loop as cl
import oracles
import robotadapt as ra
from robotadapt import report
from robotadapt.errors import ConfigError
from robotadapt.report import data as report_data
from robotadapt.report import figures, writer
from robotadapt.sim.metrics import parameter_change, tracking_metrics
from robotadapt.study import Claim, RunRecord, ScenarioOutput

EVENT_TIME = cl.DURATION / 2
PAYLOAD = 225.0
KP, KV, PSI = cl.KP, cl.KV, cl.PSI
GAMMA = [1.0, 1.0, 50.0, 50.0]

THESIS_MAP = "olson-2003"
"""The registry name of the thesis's figure map (robotadapt.registry.FIGURE_MAPS)."""

# The thesis's figures (Chapter 4 list of figures), by case and controller: typed from the thesis.
THESIS_FIGURES_BY_CASE = {
    2: {"computed_torque": {"4.1", "4.5", "4.8"}, "adaptive": {"4.1", "4.6", "4.7", "4.9"}, None: {"4.2"}},
    3: {"computed_torque": {"4.10", "4.11", "4.12"}, "adaptive": {"4.13", "4.14", "4.15", "4.16"}, None: {"4.2"}},
}


# --------------------------------------------------------------------------------------
# Independent readers and closed forms
# --------------------------------------------------------------------------------------


def png_size(data: bytes):
    """``(width, height)`` of a PNG, after checking its signature and the CRC of every chunk."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG signature"
    offset, chunks = 8, []
    while offset < len(data):
        length, kind = struct.unpack(">I4s", data[offset:offset + 8])
        body = data[offset + 8:offset + 8 + length]
        (crc,) = struct.unpack(">I", data[offset + 8 + length:offset + 12 + length])
        assert zlib.crc32(kind + body) == crc, f"bad CRC in chunk {kind!r}"
        chunks.append(kind)
        if kind == b"IHDR":
            width, height = struct.unpack(">II", body[:8])
        offset += 12 + length
    assert chunks[0] == b"IHDR" and chunks[-1] == b"IEND" and b"IDAT" in chunks
    return width, height


class PageParser(HTMLParser):
    """Collects ids, src/href attributes and every ``td`` with its attributes and text."""

    def __init__(self):
        super().__init__()
        self.ids, self.links, self.cells, self.tags, self.captions = set(), [], [], [], []
        self._cell = None
        self._caption = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append(tag)
        if "id" in attrs:
            self.ids.add(attrs["id"])
        for name in ("src", "href"):
            if name in attrs:
                self.links.append(attrs[name])
        if tag == "td":
            self._cell = [attrs, ""]
        if tag == "figcaption":
            self._caption = ""

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self.cells.append(tuple(self._cell))
            self._cell = None
        if tag == "figcaption" and self._caption is not None:
            self.captions.append(self._caption)
            self._caption = None

    def handle_data(self, text):
        if self._cell is not None:
            self._cell[1] += text
        if self._caption is not None:
            self._caption += text


def parse_page(path):
    parser = PageParser()
    parser.feed(Path(path).read_text(encoding="utf-8"))
    parser.close()
    return parser


def eq_2_9_lumped(P, q, qd):
    """``M, V`` of eq 2.9 in the lumped parameters ``P = [Izz1+Iyy2, m1 Lc1^2, m2, m3]`` (eq 3.28)."""
    d, t1d, dd = q[..., 1], qd[..., 0], qd[..., 1]
    P = np.broadcast_to(P, q.shape[:-1] + (4,))
    mass = P[..., 2] + P[..., 3]
    M = np.zeros(q.shape[:-1] + (2, 2))
    M[..., 0, 0] = P[..., 0] + P[..., 1] + mass * d**2
    M[..., 1, 1] = mass
    V = np.stack([2 * mass * d * t1d * dd, -mass * d * t1d**2], axis=-1)
    return M, V


def plant_oracle(kind, params, q, qd):
    """``(M, V, G)`` of the plant from an independent route: eq 2.9 (RP) or the reduced Lagrangian (3R)."""
    if kind == "rp":
        pairs = [oracles.eq_2_9(params, qk, qdk) for qk, qdk in zip(q, qd)]
        return tuple(np.stack(x) for x in zip(*pairs))
    return oracles.reduced_mvg(oracles.sam_complex_robot(params), q, qd)


def make_plant(kind, params=ra.sam.TABLE_4_1_TRUE):
    return ra.sam.simple_chain(params) if kind == "rp" else ra.sam.complex_model(params)


# --------------------------------------------------------------------------------------
# The study: real short simulations, written once per plant
# --------------------------------------------------------------------------------------


def build_runs(plant, reference, schedule, event_time):
    estimate = ra.sam.TABLE_4_2_ESTIMATED
    controllers = {
        "computed_torque": ("computed_torque", ra.ComputedTorque(ra.sam.simple_chain(estimate), KP, KV)),
        "adaptive": ("spong_ortega", ra.SpongOrtegaAdaptive(ra.sam.simple_parameter_model(estimate), KP, KV, PSI,
                                                             ra.AdaptationLaw(GAMMA))),
    }
    runs = {}
    for name, (kind, controller) in controllers.items():
        started = time.perf_counter()
        result = cl.run(plant, controller, reference, schedule=schedule)
        metrics = {"controller": kind, **tracking_metrics(result, plant), "wall_time_s": time.perf_counter() - started}
        if controller.is_adaptive:
            metrics["final_parameters"] = dict(zip(result.parameter_names, np.asarray(result.estimates)[-1].tolist()))
            metrics["payload_change_estimate_kg"] = parameter_change(result, {"m2": 1.0, "m3": 1.0}, event_time)
        runs[name] = RunRecord(name, kind, plant, schedule, controller, result, metrics)
    return runs


class Study:
    """The outputs written to ``out_dir`` and the paths ``write_report`` returned."""

    def __init__(self, kind, out_dir):
        self.kind = kind
        self.plant = make_plant(kind)
        self.reference = cl.exciting_reference()
        self.step = ra.payload_schedule(self.plant, [(EVENT_TIME, PAYLOAD)])
        # A "step" to the same payload: no change, same array shapes (no recompilation).
        self.constant = ra.payload_schedule(self.plant, [(EVENT_TIME, 10.0)])
        case3 = build_runs(self.plant, self.reference, self.step, EVENT_TIME)
        case2 = build_runs(self.plant, self.reference, self.constant, EVENT_TIME)
        error = case3["computed_torque"].metrics["max_cartesian_error_m"]
        shared = Claim("Fig. 4.14", "adaptive joint error about 100 times below computed torque's", "100x",
                       "1.1x", "not reproduced", "run far too short for the estimates to converge")
        self.outputs = [
            ScenarioOutput(
                "model-comparison", "Simple against complex model along the desired trajectory.", {},
                self.reference, {},
                extras={"model_comparison": report.model_comparison_series(
                    ra.sam.simple_parameter_model(ra.sam.TABLE_4_1_TRUE), self.plant, self.reference),
                    "figure_map": THESIS_MAP}),
            ScenarioOutput(
                "case2-constant", "Constant parameters (Table 4.2 estimate).", {"case": 2, "dt": cl.DT},
                self.reference, case2,
                claims=[Claim("Fig. 4.5", "computed-torque error ten times the adaptive one", "10x", "1.0x",
                              "exceeded", "too short a run"), shared], extras={"figure_map": THESIS_MAP}),
            ScenarioOutput(
                "case3-step", "Payload step from 10 to 225 kg.", {"case": 3, "payload": {"mass_kg": PAYLOAD}},
                self.reference, case3, events=[(EVENT_TIME, "payload 10 -> 225 kg")],
                claims=[Claim("Fig. 4.10", "computed-torque error up to 0.5 m", "0.5 m", f"{error:.3g} m",
                              "reproduced"), shared],
                extras={"least_squares_fit": {"m2+m3": 77.7}, "thesis_case": 3, "figure_map": THESIS_MAP}),
        ]
        self.out_dir = out_dir
        self.paths = report.write_report(self.outputs, out_dir)
        self.page = parse_page(out_dir / "report.html")

    def output(self, name):
        return next(o for o in self.outputs if o.name == name)


PLANTS = [pytest.param("rp", id="rp"), pytest.param("complex", id="complex", marks=pytest.mark.slow)]


@pytest.fixture(scope="module", params=PLANTS)
def study(request, tmp_path_factory):
    return Study(request.param, tmp_path_factory.mktemp(f"report-{request.param}"))


# --------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------


def test_every_returned_file_exists_and_nothing_else_is_written(study):
    paths = [Path(p) for p in study.paths]
    assert all(p.is_file() for p in paths)
    assert paths[-2:] == [study.out_dir / "report.md", study.out_dir / "report.html"]
    on_disk = {p for p in study.out_dir.rglob("*") if p.is_file()}
    assert on_disk == set(paths), f"unexpected files: {sorted(on_disk ^ set(paths))}"
    stems = {p.stem for p in paths if p.parent.name == "figures"}
    for stem in stems:   # every figure comes as a PNG and an SVG
        assert (study.out_dir / "figures" / f"{stem}.png").is_file()
        assert (study.out_dir / "figures" / f"{stem}.svg").is_file()


def test_figures_are_valid_png_and_svg(study):
    for path in map(Path, study.paths):
        if path.suffix == ".png":
            width, height = png_size(path.read_bytes())
            assert 600 <= width <= 2000 and 300 <= height <= 2000, (path.name, width, height)
        elif path.suffix == ".svg":
            root = ElementTree.parse(path).getroot()
            assert root.tag == "{http://www.w3.org/2000/svg}svg"
            assert root.findall(".//{http://www.w3.org/2000/svg}path"), f"{path.name} draws nothing"


def test_html_parses_and_every_reference_resolves(study):
    page = study.page
    assert {"html", "head", "body", "table", "figure", "img"} <= set(page.tags)
    embedded = 0
    for link in page.links:
        if link.startswith("data:"):
            assert link.startswith("data:image/png;base64,")
            png_size(base64.b64decode(link.split(",", 1)[1]))
            embedded += 1
        elif link.startswith("#"):
            assert link[1:] in page.ids, f"dangling anchor {link}"
        else:
            assert not re.match(r"^[a-z]+:|^/", link), f"non-relative reference {link}"
            assert (study.out_dir / link).is_file(), f"missing {link}"
    figures_written = [p for p in map(Path, study.paths) if p.suffix == ".png"]
    assert embedded == len(figures_written)
    linked = {link for link in page.links if link.startswith("figures/")}
    assert linked == {p.relative_to(study.out_dir).as_posix() for p in map(Path, study.paths)
                      if p.parent.name == "figures"}


def test_markdown_references_resolve(study):
    text = (study.out_dir / "report.md").read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)]+)\)", text)
    headings = {re.sub(r"[^\w\- ]", "", line.lstrip("#").strip().lower()).replace(" ", "-")
                for line in text.splitlines() if line.startswith("#")}
    anchors = [t[1:] for t in targets if t.startswith("#")]
    assert anchors and set(anchors) <= headings, set(anchors) - headings
    files = [t for t in targets if not t.startswith("#")]
    assert files, "report.md references no figure"
    for target in files:
        assert (study.out_dir / target).is_file(), target
    assert {t for t in files if t.endswith(".png")} == {
        p.relative_to(study.out_dir).as_posix() for p in map(Path, study.paths) if p.suffix == ".png"}


# --------------------------------------------------------------------------------------
# Content: numbers, claims, thesis numbers, configuration
# --------------------------------------------------------------------------------------


def flatten(metrics, prefix):
    for key, value in metrics.items():
        if key == "controller":
            continue
        if isinstance(value, dict):
            yield from flatten(value, prefix + (key,))
        else:
            yield "/".join(prefix + (key,)), float(value)


def test_metric_numbers_in_the_html_equal_the_metrics(study):
    cells = {attrs["data-key"]: (attrs.get("data-value"), text) for attrs, text in study.page.cells
             if "data-key" in attrs}
    checked = 0
    for output in study.outputs:
        for name, run in output.runs.items():
            for key, value in flatten(run.metrics, (output.name, name)):
                assert key in cells, f"metric {key} missing from the report"
                exact, shown = cells[key]
                assert float(exact) == value, (key, exact, value)
                assert float(shown) == pytest.approx(value, rel=5e-4), (key, shown, value)
                checked += 1
    # 4 runs: errors, Cartesian error, wall time; 2 adaptive runs: final parameters, payload change
    assert checked == 4 * (2 * 2 + 1 + 1) + 2 * (4 + 1)
    assert "wall time (s)" in (study.out_dir / "report.md").read_text(encoding="utf-8")


def test_claims_table_holds_every_claim_and_verdict(study):
    cells = {attrs["data-key"]: text for attrs, text in study.page.cells if "data-key" in attrs}
    classes = {attrs["data-key"]: attrs.get("class") for attrs, _ in study.page.cells if "data-key" in attrs}
    count = 0
    for output in study.outputs:
        for index, claim in enumerate(output.claims):
            assert cells[f"{output.name}/claims/{index}/verdict"] == claim.verdict
            assert cells[f"{output.name}/claims/{index}/measured"] == claim.measured_value
            assert classes[f"{output.name}/claims/{index}/verdict"] == claim.verdict.replace(" ", "-")
            count += 1
    assert count == 4
    markdown = (study.out_dir / "report.md").read_text(encoding="utf-8")
    for output in study.outputs:
        for claim in output.claims:
            assert re.search(rf"\| {re.escape(claim.measured_value)} \| {claim.verdict} \|", markdown)


def test_figure_captions_carry_the_thesis_numbers(study):
    all_numbers = set()
    for caption in study.page.captions:
        found = re.search(r"\(thesis Figs?\. ([0-9., ]+)\)", caption)
        all_numbers |= set(found.group(1).split(", ")) if found else set()
    expected = {"2.4"} | set().union(*(s for case in THESIS_FIGURES_BY_CASE.values() for s in case.values()))
    assert all_numbers == expected
    # and figure by figure: the errors of the adaptive run of the step case are Fig. 4.14
    html_text = (study.out_dir / "report.html").read_text(encoding="utf-8")
    for case, scenario in ((2, "case2-constant"), (3, "case3-step")):
        for run, wanted in THESIS_FIGURES_BY_CASE[case].items():
            if run is None:
                continue
            pattern = rf"Figure \d+ \(thesis Figs?\. ([0-9., ]+)\)\.</b> [^<]*run {run} "
            got = set()
            for match in re.finditer(pattern, html_text):
                got |= set(match.group(1).split(", "))
            assert wanted - {"4.1", "4.10", "4.13"} <= got, (scenario, run, got)


def test_runs_table_states_gains_adaptation_and_events(study):
    text = (study.out_dir / "report.md").read_text(encoding="utf-8")
    assert "kp = [" + ", ".join(f"{k:.4g}" for k in KP) + "]" in text
    assert "kv = [" + ", ".join(f"{k:.4g}" for k in KV) + "]" in text
    assert "law.gamma = [" + ", ".join(f"{g:.4g}" for g in GAMMA) + "]" in text
    assert "m_payload 10 → 225" in text
    assert '"mass_kg": 225.0' in text   # the resolved configuration
    assert '"m2+m3": 77.7' in text      # extras listed as further results


def test_configuration_and_extras_are_collapsed(study):
    html_text = (study.out_dir / "report.html").read_text(encoding="utf-8")
    for output in study.outputs:
        assert f"<details><summary>Resolved configuration of scenario {output.name}</summary>" in html_text
    assert "<details open>" not in html_text
    markdown = (study.out_dir / "report.md").read_text(encoding="utf-8")
    assert "<details><summary>Resolved configuration of scenario case3-step</summary>" in markdown


def test_final_estimates_are_window_means_beside_the_last_sample(study):
    cells = {attrs["data-key"]: float(attrs["data-value"]) for attrs, _ in study.page.cells
             if "data-key" in attrs and "data-value" in attrs}
    run = study.output("case3-step").runs["adaptive"]
    t, estimates = np.asarray(run.result.t), np.asarray(run.result.estimates)
    window = 0.5      # the fixture's configuration has no analysis.payload_window: its declared default, 0.5 s
    kept = t >= t[-1] - window
    assert 1 < kept.sum() < t.size
    for k, name in enumerate(run.result.parameter_names):
        assert cells[f"case3-step/adaptive/final_estimate/{name}"] == pytest.approx(estimates[kept, k].mean(),
                                                                                    rel=1e-12)
        assert cells[f"case3-step/adaptive/final_parameters/{name}"] == estimates[-1, k]
    assert f"mean over the last {window:g} s" in (study.out_dir / "report.md").read_text(encoding="utf-8")


def test_error_overlay_comes_first_with_every_run(study):
    figures_of = [p for p in map(Path, study.paths) if p.suffix == ".svg" and p.stem.startswith("case3-step_")]
    assert figures_of[0].stem == "case3-step_errors-overlay"
    svg = figures_of[0].read_text()
    for colour in figures.run_colours(["computed_torque", "adaptive"]).values():
        assert f"stroke: {colour}" in svg
    assert not (study.out_dir / "figures" / "model-comparison_errors-overlay.svg").exists()   # no runs, no overlay


# --------------------------------------------------------------------------------------
# Figure data against closed forms and oracles
# --------------------------------------------------------------------------------------


def test_model_comparison_series_matches_the_oracles_and_direct_mvg(study):
    series = study.output("model-comparison").extras["model_comparison"]
    reference = study.reference
    assert series["t"].shape == (report.TERM_POINTS,) and series["t"][0] == 0.0 and series["t"][-1] == pytest.approx(cl.DURATION)
    index = np.searchsorted(np.asarray(reference.t), series["t"])
    np.testing.assert_array_equal(series["q"], np.asarray(reference.q)[index])
    M, V = eq_2_9_lumped(ra.sam.simple_parameters(ra.sam.TABLE_4_1_TRUE), series["q"], series["qd"])
    oracles.compare("report: simple model series vs eq 2.9", series["simple"]["M"], M)
    oracles.compare("report: simple model series vs eq 2.9 (V)", series["simple"]["V"], V)
    oracles.compare("report: simple model series G = 0", series["simple"]["G"], np.zeros_like(V), atol=1e-9)
    expected = plant_oracle(study.kind, dict(ra.sam.TABLE_4_1_TRUE), series["q"], series["qd"])
    for term, value in zip("MVG", expected):
        oracles.compare(f"report: complex series {term} vs oracle ({study.kind})", series["complex"][term], value,
                        rtol=1e-9)
    for k in (0, 250, report.TERM_POINTS - 1):   # direct calls, one state at a time
        for name, model in (("simple", ra.sam.simple_parameter_model(ra.sam.TABLE_4_1_TRUE)), ("complex", study.plant)):
            direct = ra.mvg(model, series["q"][k], series["qd"][k])
            for term, value in zip("MVG", direct):
                oracles.compare(f"report: {name} series vs direct mvg", series[name][term][k], value, rtol=1e-12)


def test_dynamic_terms_follow_the_estimate_and_the_schedule(study):
    run = study.output("case3-step").runs["adaptive"]
    terms = report.run_dynamic_terms(run)
    t = terms["t"]
    index = np.searchsorted(np.asarray(run.result.t), t)
    q, qd = np.asarray(run.result.q)[index], np.asarray(run.result.qd)[index]
    estimates = np.asarray(run.result.estimates)[index]
    assert np.ptp(estimates[:, 2]) > 1.0   # the estimate moves, so the check below is not vacuous
    M, V = eq_2_9_lumped(estimates, q, qd)
    oracles.compare("report: controller model terms vs eq 2.9 at the estimate", terms["model"]["M"], M)
    oracles.compare("report: controller model terms vs eq 2.9 at the estimate (V)", terms["model"]["V"], V)
    for before in (True, False):
        mask = t < EVENT_TIME if before else t >= EVENT_TIME
        params = dict(ra.sam.TABLE_4_1_TRUE, m3=10.0 if before else PAYLOAD)
        expected = plant_oracle(study.kind, params, q[mask], qd[mask])
        for term, value in zip("MVG", expected):
            oracles.compare(f"report: plant terms vs oracle at the scheduled payload ({study.kind})",
                            terms["plant"][term][mask], value, rtol=1e-9)


def test_cartesian_paths_are_the_end_effector_positions(study):
    run = study.output("case3-step").runs["computed_torque"]
    paths = report.run_cartesian_paths(run, event_times=[EVENT_TIME])
    index = np.searchsorted(np.asarray(run.result.t), paths["t"])
    depth = -ra.sam.Z_DEFAULT   # RP: frame {3} at L2 = Z below frame {2}; 3R: the hand at depth Z
    for key, q in (("desired", run.result.q_desired), ("actual", run.result.q)):
        q = np.asarray(q)[index]
        expected = np.stack([q[:, 1] * np.cos(q[:, 0]), q[:, 1] * np.sin(q[:, 0]), np.full(len(q), depth)], -1)
        oracles.compare(f"report: {key} end-effector path vs (d cos theta1, d sin theta1, -Z)", paths[key], expected)
    first_after = int(np.searchsorted(np.asarray(run.result.t), EVENT_TIME))
    q = np.asarray(run.result.q)[first_after]
    np.testing.assert_allclose(paths["events"][0, :2], [q[1] * np.cos(q[0]), q[1] * np.sin(q[0])], rtol=1e-12)
    assert {first_after - 1, first_after} <= set(index.tolist())


def test_run_colours_are_consistent_across_figures(study):
    colours = figures.run_colours(["computed_torque", "adaptive"])
    for name, colour in colours.items():
        other = next(c for n, c in colours.items() if n != name)
        for scenario in ("case2-constant", "case3-step"):
            svg = (study.out_dir / "figures" / f"{scenario}_errors_{name}.svg").read_text()
            assert f"stroke: {colour}" in svg and f"stroke: {other}" not in svg


# --------------------------------------------------------------------------------------
# Atomicity and errors
# --------------------------------------------------------------------------------------


def test_a_failed_figure_leaves_no_report(study, tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.html").write_text("stale")
    (out / "report.md").write_text("stale")

    def broken(*args, **kwargs):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(figures, "figure_errors", broken)
    with pytest.raises(RuntimeError, match="figure failed"):
        report.write_report(study.outputs[1:2], out)
    assert not (out / "report.html").exists() and not (out / "report.md").exists()
    assert not list(out.rglob("*.partial"))


def test_a_failed_save_leaves_no_partial_file(study, tmp_path, monkeypatch):
    out = tmp_path / "out"
    original = figures.Figure.savefig

    def fail_on_svg(self, fname, *args, **kwargs):
        if kwargs.get("format") == "svg":
            Path(fname).write_text("<svg")   # half-written
            raise OSError("disk full")
        return original(self, fname, *args, **kwargs)

    monkeypatch.setattr(figures.Figure, "savefig", fail_on_svg)
    with pytest.raises(OSError, match="disk full"):
        report.write_report(study.outputs[:1], out)
    assert not (out / "report.html").exists()
    assert not list(out.rglob("*.svg")) and not list(out.rglob("*.partial"))


def test_malformed_outputs_are_refused_before_writing(study, tmp_path):
    out = tmp_path / "refused"
    good = study.output("case3-step")
    bad_claim = ScenarioOutput("x", "", {}, study.reference, {}, claims=[Claim("Fig. 1", "s", "1", "2", "maybe")])
    bad_comparison = ScenarioOutput("y", "", {}, study.reference, {}, extras={"model_comparison": {"t": [0.0]}})
    cases = [
        (good, "list of ScenarioOutput"),
        ([], "at least one"),
        ([good, good], "appears twice"),
        (["case"], "ScenarioOutput records"),
        ([bad_claim], "verdict 'maybe'"),
        ([bad_comparison], r"lacks \['q', 'qd', 'simple'"),
    ]
    for outputs, message in cases:
        with pytest.raises(ConfigError, match=message):
            report.write_report(outputs, out)
    assert not out.exists()


# --------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------


def test_sample_indices_keep_ends_and_both_sides_of_events():
    t = np.arange(10001) * 0.001
    index = report.sample_indices(t, 200, event_times=[2.0, 7.3337, 20.0])
    assert index[0] == 0 and index[-1] == 10000
    assert np.all(np.diff(index) > 0) and len(index) <= 200 + 2 * 2
    assert {1999, 2000, 7333, 7334} <= set(index.tolist())
    np.testing.assert_array_equal(report.sample_indices(t[:50], 200), np.arange(50))
    with pytest.raises(ConfigError, match="at least 2"):
        report.sample_indices(t, 1)


def test_units_of_terms_follow_the_coordinate_kinds():
    assert report_data.inertia_unit("revolute", "revolute") == "kg m²"
    assert report_data.inertia_unit("prismatic", "prismatic") == "kg"
    assert report_data.inertia_unit("prismatic", "revolute") == "kg m"
    terms = {"M": np.ones((4, 2, 2)), "V": np.ones((4, 2)), "G": np.zeros((4, 2))}
    labels = [(label, unit) for label, unit, *_ in figures.term_list(terms, terms, ("revolute", "prismatic"))]
    assert labels == [("M11", "kg m²"), ("M22", "kg"), ("V1", "N m"), ("V2", "N")]
    noisy = dict(terms, G=np.array([[0.0, 1e-13]] * 4))   # rounding noise is not a gravity term
    assert len(figures.term_list(noisy, terms, ("revolute", "prismatic"))) == 4


def test_thesis_case_inference_and_override(study):
    def case(output):
        return writer.figure_map(output).case(output)

    assert case(study.output("case2-constant")) == 2
    assert case(study.output("case3-step")) == 3
    assert case(study.output("model-comparison")) is None
    adaptive_only = ScenarioOutput("c1", "", {}, study.reference,
                                   {"adaptive": study.output("case2-constant").runs["adaptive"]},
                                   extras={"figure_map": THESIS_MAP})
    assert case(adaptive_only) == 1
    with pytest.raises(ConfigError, match="must be 1, 2, 3 or None"):
        case(ScenarioOutput("c", "", {}, None, {}, extras={"thesis_case": 4, "figure_map": THESIS_MAP}))


def test_runs_the_thesis_did_not_have_get_no_thesis_number(study, tmp_path):
    case3 = study.output("case3-step")
    runs = {name: RunRecord(run.name, run.controller_kind, run.plant, run.schedule, run.controller, run.result,
                            {**run.metrics, "model": "sam-simple-augmented" if name == "adaptive" else "sam-simple"})
            for name, run in case3.runs.items()}
    output = ScenarioOutput("ours", case3.description, {}, case3.reference, runs, events=case3.events,
                            extras=case3.extras)
    report.write_report([output], tmp_path)
    html_text = (tmp_path / "report.html").read_text(encoding="utf-8")
    numbered = {match.group(2): match.group(1) for match in
                re.finditer(r"Figure \d+ \(thesis Figs?\. ([0-9., ]+)\)\.</b> [^<]*run (\w+) ", html_text)}
    assert "adaptive" not in numbered and numbered.get("computed_torque")
    svg = (tmp_path / "figures" / "ours_cartesian.svg").read_text(encoding="utf-8")   # the panel titles
    assert "Thesis Fig. 4.10: computed_torque" in svg and "4.13" not in svg


def test_without_a_figure_map_no_figure_has_a_publication_number(study, tmp_path):
    case3 = study.output("case3-step")
    plain = ScenarioOutput("plain", case3.description, {}, case3.reference, case3.runs, events=case3.events)
    assert writer.figure_map(plain).case(plain) is None
    report.write_report([plain], tmp_path)
    page = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "thesis Fig" not in page and "Figure 1" in page
    assert "No thesis case: the run figures carry no thesis number." in page


def test_the_data_functions_import_without_matplotlib():
    code = ("import sys, robotadapt.report as r; r.model_comparison_series; "
            "assert 'matplotlib' not in sys.modules; r.write_report; assert 'matplotlib' in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)




def test_an_online_reference_is_drawn_from_the_first_completed_run():
    # A [transducer] scenario's reference is generated inside the loop from the measured force, so it has
    # no trajectory of its own: the report draws the first completed run's recorded setpoints and says so.
    from types import SimpleNamespace

    from robotadapt.report.writer import _drawn_reference

    t = np.linspace(0.0, 1.0, 11)
    result = SimpleNamespace(t=t, q_desired=np.c_[t, 2 * t], qd_desired=np.ones((11, 2)), qdd_desired=np.zeros((11, 2)))
    failed = SimpleNamespace(name="first", metrics={"status": "failed"}, result=None)
    completed = SimpleNamespace(name="second", metrics={"status": "completed"}, result=result)
    online = SimpleNamespace(name="sensed", reference=object(), runs={"first": failed, "second": completed})
    drawn, caption = _drawn_reference(online)
    assert drawn.q is result.q_desired and drawn.qd is result.qd_desired and drawn.qdd is result.qdd_desired
    assert "run second" in caption and "generated online" in caption
    sampled = SimpleNamespace(t=t, q=result.q_desired)
    assert _drawn_reference(SimpleNamespace(reference=sampled, runs={}))[0] is sampled
    assert _drawn_reference(SimpleNamespace(reference=object(), runs={"first": failed})) == (None, "")


@pytest.mark.slow
def test_a_transducer_scenario_reports_its_recorded_reference(tmp_path):
    import dataclasses

    from robotadapt import config, pipeline

    plain = config.load("thesis-case3")
    text = config.to_toml(plain) + '\n[transducer]\nwhite_std = 0.3\n[transducer.filter]\nkind = "first_order"\n' \
                                   "time_constant = 0.02\n"
    scenario = config.parse(config.loads(text, "sensed.toml").to_dict(), "sensed.toml",
                            {"simulation.duration": 0.3, "events[0].time": 0.15})
    scenario = dataclasses.replace(scenario, controllers=scenario.controllers[:1])
    summary = pipeline.run_to_directory(scenario, tmp_path)
    assert summary.ok, summary.failures
    assert "the reference is generated online from the measured handle force" in (tmp_path / "report.md").read_text()
    assert (tmp_path / "figures" / "thesis-case3_reference.png").is_file()
