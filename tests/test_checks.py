"""``[checks]``: loading, the pass/fail verdicts and exit status 3, the JUnit report, resume, orchestrator.testing,
and the Python API's verdicts (``Results.checks()``), which are the CLI's.

One small sweep (the NSTSMC from theta0 = 0.1 and 0.3 rad, 8 s) is run once per module; its
settling times (4.72 s and 5.30 s at band 1e-3) put a 5 s bound between the two runs.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import junitparser
import pandas as pd
import pytest
from lxml import etree

import orchestrator as orc
from orchestrator.cli import main
from orchestrator.errors import ConfigError
from orchestrator.plan.checks import CHECK_FAILED
from orchestrator.plan.sweep import load_sweep
from orchestrator.testing import assert_bounded, assert_close_to, assert_settles, assert_tracks

SWEEP = """\
name = "{name}"
system = "cart_pendulum_nstsmc"
record = ["plant.theta", "plant.x", "controller.F"]

[simulation]
stop_time = 8.0

[sweep.axes]
"plant.theta0" = {{ values = [0.1, 0.3] }}

[metrics]
"plant.theta" = {{ target = 0.0, band = 1e-3 }}
"controller.F" = {{ effort = true }}
{checks}
"""

# The JUnit format as GitLab (artifacts:reports:junit) and Jenkins' JUnit plugin document it:
# written from their documentation, not copied from a schema file.
JUNIT_XSD = b"""<?xml version="1.0"?>
<xs:schema xmlns:xs="http://www.w3.org/2001/XMLSchema" elementFormDefault="qualified">
  <xs:complexType name="result">
    <xs:simpleContent>
      <xs:extension base="xs:string">
        <xs:attribute name="message" type="xs:string" use="required"/>
        <xs:attribute name="type" type="xs:string"/>
      </xs:extension>
    </xs:simpleContent>
  </xs:complexType>
  <xs:complexType name="testcase">
    <xs:sequence>
      <xs:choice minOccurs="0" maxOccurs="unbounded">
        <xs:element name="failure" type="result"/>
        <xs:element name="error" type="result"/>
        <xs:element name="skipped"/>
        <xs:element name="system-out" type="xs:string"/>
        <xs:element name="system-err" type="xs:string"/>
      </xs:choice>
    </xs:sequence>
    <xs:attribute name="name" type="xs:string" use="required"/>
    <xs:attribute name="classname" type="xs:string" use="required"/>
    <xs:attribute name="time" type="xs:decimal"/>
  </xs:complexType>
  <xs:complexType name="testsuite">
    <xs:sequence>
      <xs:element name="testcase" type="testcase" minOccurs="0" maxOccurs="unbounded"/>
    </xs:sequence>
    <xs:attribute name="name" type="xs:string" use="required"/>
    <xs:attribute name="tests" type="xs:nonNegativeInteger" use="required"/>
    <xs:attribute name="failures" type="xs:nonNegativeInteger"/>
    <xs:attribute name="errors" type="xs:nonNegativeInteger"/>
    <xs:attribute name="skipped" type="xs:nonNegativeInteger"/>
    <xs:attribute name="time" type="xs:decimal"/>
  </xs:complexType>
  <xs:element name="testsuites">
    <xs:complexType>
      <xs:sequence>
        <xs:element name="testsuite" type="testsuite" maxOccurs="unbounded"/>
      </xs:sequence>
      <xs:attribute name="name" type="xs:string"/>
      <xs:attribute name="tests" type="xs:nonNegativeInteger"/>
      <xs:attribute name="failures" type="xs:nonNegativeInteger"/>
      <xs:attribute name="errors" type="xs:nonNegativeInteger"/>
      <xs:attribute name="skipped" type="xs:nonNegativeInteger"/>
      <xs:attribute name="time" type="xs:decimal"/>
    </xs:complexType>
  </xs:element>
</xs:schema>
"""


def _write(folder: Path, name: str, checks: str) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(SWEEP.format(name=name, checks=checks), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def done(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished sweep without checks: the reference folder and the runs the checks judge."""
    folder = tmp_path_factory.mktemp("checks")
    assert main([str(_write(folder, "base", "")), "--workers", "2", "--out", str(folder / "base")]) == 0
    return folder


def _summary(folder: Path) -> pd.DataFrame:
    return pd.read_parquet(folder / "summary.parquet")


def test_the_two_runs_straddle_the_bound(done: Path) -> None:
    settling = _summary(done / "base")["plant.theta.settling_time"].tolist()
    assert settling[0] < 5.0 < settling[1] < 6.0  # what every verdict below rests on


@pytest.mark.parametrize(("checks", "message"), [
    ('[checks]\n"plant.theta.settling_tme" = { max = 6.0 }',
     r"unknown metric column 'plant.theta.settling_tme' in \[checks\]; did you mean 'plant.theta.settling_time'"),
    ('[checks]\n"plant.theta.settling_time" = { maximum = 6.0 }', r"unknown key 'maximum'.*did you mean 'max'"),
    ('[checks]\n"plant.theta.settling_time" = { max = 6.0, over = "avg" }', r"unknown over 'avg'"),
    ('[checks]\n"plant.theta.settling_time" = { min = 6.0, max = 5.0 }', r"expected min <= max"),
    ('[checks]\n"plant.theta.settling_time" = {}', r"expected max = <limit> and/or min = <limit>"),
    ('[checks.reference]\nfolder = "ref"\nrtoll = 0.1', r"unknown key 'rtoll' in \[checks.reference\]; did you mean"),
    ('[checks.reference]\nrtol = 0.1', r"\[checks.reference\]: folder is missing"),
    ('[checks.reference]\nfolder = "ref"\nrtol = -0.1', r"rtol: expected a finite number >= 0, received -0.1"),
])
def test_a_wrong_checks_table_is_refused_naming_the_place(tmp_path: Path, checks: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_sweep(_write(tmp_path, "bad", checks))


def test_passing_checks_exit_0_with_a_table(done: Path, capsys: pytest.CaptureFixture) -> None:
    checks = '[checks]\n"plant.theta.settling_time" = { max = 6.0 }\n"controller.F.peak" = { max = 80.0 }\n' \
             '"plant.theta.iae" = { max = 0.5, over = "mean" }'
    out = done / "pass"
    assert main([str(_write(done, "pass", checks)), "--workers", "2", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "checks: 3 of 3 passed" in text
    assert "plant.theta.settling_time <= 6" in text and "pass 2 runs" in text
    mean = _summary(out)["plant.theta.iae"].mean()
    assert f"mean of plant.theta.iae over 2 runs = {mean:.4g}, expected <= 0.5" in text


def _failing(done: Path, name: str) -> Path:
    shutil.copytree(done / "base", done / name)  # the same runs: the sweep resumes them, nothing reruns
    return _write(done, name, '[checks]\n"plant.theta.settling_time" = { max = 5.0 }\n'
                              '"controller.F.peak" = { max = 80.0 }')


def test_a_failed_check_exits_3_names_run_value_and_bound_and_keeps_the_results(
        done: Path, capsys: pytest.CaptureFixture) -> None:
    path = _failing(done, "fail")
    out = done / "fail"
    assert main([str(path), "--out", str(out), "--junit", str(done / "fail.xml")]) == CHECK_FAILED == 3
    captured = capsys.readouterr()
    settling = _summary(out)["plant.theta.settling_time"][1]
    assert "0 runs now" in captured.out  # the runs were resumed from the copied folder
    assert "checks: 1 of 2 passed (1 failed result)" in captured.out
    assert "plant.theta.settling_time <= 5  FAIL 1 of 2 runs  (first: run 1)" in captured.out
    assert f"failed: run 1: plant.theta.settling_time = {settling:.4g}, expected <= 5" in captured.out
    assert f"exit status 3); the results are kept in {out}" in captured.err
    # Resume works as before: the same command reads every run back and gives the same verdict.
    assert main([str(path), "--out", str(out)]) == 3
    assert "0 runs now" in capsys.readouterr().out
    assert len(_summary(out)) == 2


def test_the_junit_report_is_valid_and_carries_value_and_bound(done: Path) -> None:
    report = done / "fail.xml"
    if not report.exists():
        assert main([str(_failing(done, "fail-junit")), "--out", str(done / "fail-junit"),
                     "--junit", str(report)]) == 3
    document = etree.parse(str(report))
    schema = etree.XMLSchema(etree.fromstring(JUNIT_XSD))
    assert schema.validate(document), schema.error_log
    # Read back as a CI reader does: one case per run and check (2 runs x (finishes + 2 checks)).
    suite = next(iter(junitparser.JUnitXml.fromfile(str(report))))
    assert (suite.tests, suite.failures, suite.errors) == (6, 1, 0)
    failed = [case for case in suite if not case.is_passed]
    assert [(case.classname, case.name) for case in failed] == [("fail.run 1", "plant.theta.settling_time <= 5")]
    settling = _summary(done / "base")["plant.theta.settling_time"][1]
    assert failed[0].result[0].message == f"run 1: plant.theta.settling_time = {settling:.4g}, expected <= 5"


def test_a_reference_folder_catches_a_metric_worse_by_more_than_rtol(done: Path, capsys: pytest.CaptureFixture) -> None:
    reference = done / "reference"
    shutil.copytree(done / "base", reference)
    same = _write(done, "same", '[checks.reference]\nfolder = "reference"\nrtol = 0.05')
    shutil.copytree(done / "base", done / "same")
    assert main([str(same), "--out", str(done / "same")]) == 0
    assert "no metric worse than" in capsys.readouterr().out
    # A reference whose run 1 settled 10 % sooner: this run's 5.3 s is 11 % worse, beyond 5 %.
    summary = _summary(reference)
    summary.loc[1, "plant.theta.settling_time"] /= 1.1
    summary.to_parquet(reference / "summary.parquet", index=False)
    assert main([str(same), "--out", str(done / "same")]) == 3
    text = capsys.readouterr().out
    now = _summary(done / "same")["plant.theta.settling_time"][1]
    assert f"failed: run 1: plant.theta.settling_time = {now:.4g}, reference {now / 1.1:.4g}: expected |value| <= " \
           f"{now / 1.1 * 1.05:.4g} (+10 %)" in text
    with pytest.raises(AssertionError, match=r"1 of 2 runs .* fail:\n  run 1: plant.theta.settling_time = "):
        assert_close_to(done / "same", reference)
    assert_close_to(done / "same", reference, rtol=0.12)


def test_a_reference_of_other_runs_is_refused_before_running(done: Path, capsys: pytest.CaptureFixture) -> None:
    other = done / "other.toml"
    other.write_text(SWEEP.format(name="other", checks='[checks.reference]\nfolder = "base"').replace(
        "[0.1, 0.3]", "[0.1, 0.2]"), encoding="utf-8")
    assert main([str(other), "--out", str(done / "other")]) == 2
    assert "run 1 has plant.theta0 = 0.3, this file 0.2; expected a results folder of the same runs" in \
        capsys.readouterr().err
    assert not (done / "other").exists()


def test_assertions_name_the_run_the_value_and_the_bound(done: Path) -> None:
    base = done / "base"
    summary = _summary(base)
    assert_settles(base, "plant.theta", within=6.0)
    with pytest.raises(AssertionError) as info:
        assert_settles(base, "plant.theta", within=5.0)
    assert str(info.value).splitlines()[1].strip() == \
        f"run 1: plant.theta.settling_time = {summary['plant.theta.settling_time'][1]:.4g}, expected <= 5 " \
        f"(plant.theta0 = 0.3)"
    # Two routes to one number: a band given is computed from the series, as the summary's is.
    assert_settles(base, "plant.theta", within=summary["plant.theta.settling_time"].max(), band=1e-3)
    with pytest.raises(AssertionError, match="run 1"):
        assert_settles(base, "plant.theta", within=summary["plant.theta.settling_time"].max() - 1e-9, band=1e-3)
    # plant.x has no [metrics] entry: its peak comes from the recorded series.
    assert_bounded(base, "controller.F", summary["controller.F.peak"].max())
    with pytest.raises(AssertionError, match=r"run 1: controller.F.peak = .*, expected <= 50"):
        assert_bounded(base, "controller.F", 50.0)
    with pytest.raises(AssertionError, match=r"plant.x.peak = .*, expected <= 0.001"):
        assert_bounded(base, "plant.x", 1e-3)
    assert_tracks(base, "plant.theta", summary["plant.theta.iae"].max())
    with pytest.raises(AssertionError, match=r"run 1: plant.theta.iae"):
        assert_tracks(base, "plant.theta", summary["plant.theta.iae"].min(), runs=[1])
    with pytest.raises(ValueError, match="has no column plant.x.settling_time; give band="):
        assert_settles(base, "plant.x", within=5.0)


def test_a_failed_run_fails_every_check_on_it_and_every_statistic() -> None:
    from orchestrator.plan.checks import Bound, Checks, checked_rows, evaluate, finished

    summary = pd.DataFrame({"run": [0, 1, 2], "status": ["ok", "failed", "ok"],
                            "error": ["", "controller: theta = 1.6 at t = 2.0 s is outside the controller's domain "
                                          "(-1.5708, 1.5708)", ""],
                            "wall_time": [1.0, 1.0, 1.0], "plant.theta.iae": [0.1, float("nan"), 0.3]})
    rows = checked_rows(summary)
    checks = Checks((Bound("plant.theta.iae", max=0.2), Bound("plant.theta.iae", max=1.0, over="max"),
                     Bound("plant.theta.iae", min=0.05, over="min")))
    results = evaluate(checks, rows)
    assert [(r.run, r.passed) for r in results] == [("run 0", True), ("run 1", False), ("run 2", False),
                                                    (None, False), (None, False)]
    assert results[1].message.startswith("run 1: the run failed: controller: theta = 1.6 at t = 2.0 s")
    assert results[2].message == "run 2: plant.theta.iae = 0.3, expected <= 0.2"
    assert results[3].message == "max of plant.theta.iae over 3 runs = NaN, expected <= 1 (NaN: a run failed or " \
                                 "did not settle)"
    assert [r.passed for r in finished(rows)] == [True, False, True]


TUNE = """\
name = "{name}"
system = "cart_pendulum_nstsmc"
record = ["plant.theta", "controller.F"]

[simulation]
stop_time = 8.0

[parameters]
"plant.theta0" = 0.3

[metrics]
"plant.theta" = {{ target = 0.0, band = 1e-3 }}
"controller.F" = {{ effort = true }}

[tune]
popsize = 5

[tune.parameters]
"controller.alpha_bar" = {{ low = 2.0, high = 4.0 }}

[tune.objective]
"plant.theta.settling_time" = 1.0

[tune.budget]
evaluations = 5

[checks]
"plant.theta.settling_time" = {{ max = {bound} }}
"""


def test_a_tunings_checks_judge_its_best_candidate(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "tune.toml"
    path.write_text(TUNE.format(name="tuned", bound=1.0), encoding="utf-8")
    out = tmp_path / "tuned"
    assert main(["tune", str(path), "--workers", "2", "--out", str(out), "--junit", str(tmp_path / "t.xml")]) == 3
    text = capsys.readouterr().out
    best = next(line for line in text.splitlines() if line.startswith("best: candidate "))
    candidate = int(best.split()[2].rstrip(":"))
    summary = _summary(out)
    settling = summary.loc[summary["candidate"] == candidate, "plant.theta.settling_time"].item()
    assert f"objective {settling:.6g}" in best  # one scenario: the objective is its settling time
    assert f"failed: scenario tune-0: plant.theta.settling_time = {settling:.4g}, expected <= 1" in text
    # The API resumes the tuning (nothing runs) and gives the same verdicts and JUnit report.
    report = orc.read_tune(path, out=out).run(progress=False, junit=tmp_path / "api.xml").checks()
    assert str(report) in text and _xml(tmp_path / "api.xml") == _xml(tmp_path / "t.xml")
    assert [(r.run, r.value, r.passed) for r in report.failures] == [("scenario tune-0", settling, False)]
    pd.testing.assert_frame_equal(orc.read_results(out).checks().to_frame(), report.to_frame())  # from the manifest
    # The same bound above the best settling time passes, read back from the folder (the checks change no result).
    path.write_text(TUNE.format(name="tuned", bound=settling + 0.01), encoding="utf-8")
    assert main(["tune", str(path), "--out", str(out)]) == 0
    assert "checks: 1 of 1 passed" in capsys.readouterr().out


def test_a_failed_run_exits_1_and_the_junit_report_says_why(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = _write(tmp_path, "falls", '[checks]\n"plant.theta.settling_time" = { max = 6.0 }')
    path.write_text(path.read_text(encoding="utf-8").replace("[0.1, 0.3]", "[0.1, 1.58]"), encoding="utf-8")
    report = tmp_path / "falls.xml"
    assert main([str(path), "--workers", "2", "--out", str(tmp_path / "falls"), "--junit", str(report)]) == 1
    assert "failed: run 1: the run failed: controller at t = 0.0: fmi2DoStep returned discard" in capsys.readouterr().out
    suite = next(iter(junitparser.JUnitXml.fromfile(str(report))))
    failed = {(case.classname, case.name): case.result[0].message for case in suite if not case.is_passed}
    assert set(failed) == {("falls.run 1", "run finishes"), ("falls.run 1", "plant.theta.settling_time <= 6")}
    assert "controller: theta = 1.58 at t = 0.0 s is outside the controller's domain" in \
        failed[("falls.run 1", "run finishes")]


# -- the Python API ------------------------------------------------------------------------------

def _xml(path: Path) -> tuple:
    """A JUnit file as nested (tag, attributes but times, text) tuples: what a CI reader reads of it."""
    def node(element: etree._Element) -> tuple:
        attributes = {k: v for k, v in element.attrib.items() if k not in ("time", "timestamp")}
        return element.tag, attributes, (element.text or "").strip(), tuple(node(child) for child in element)
    return node(etree.parse(str(path)).getroot())


def test_the_api_gives_the_cli_verdicts_and_junit_report(done: Path, capsys: pytest.CaptureFixture) -> None:
    path = _failing(done, "api")
    assert main([str(path), "--out", str(done / "api"), "--junit", str(done / "api-cli.xml")]) == 3
    printed = capsys.readouterr().out
    results = orc.read_sweep(path, out=done / "api").run(progress=False, junit=done / "api-py.xml")  # runs nothing
    report = results.checks()
    assert str(report) in printed and str(report).startswith("checks: 1 of 2 passed (1 failed result)")
    assert _xml(done / "api-py.xml") == _xml(done / "api-cli.xml")
    settling = _summary(done / "base")["plant.theta.settling_time"][1]
    assert not report.passed
    [failed] = report.failures
    assert (failed.check, failed.run, failed.value, failed.bound) == \
        ("plant.theta.settling_time <= 5", "run 1", settling, "<= 5")
    assert failed.message == f"run 1: plant.theta.settling_time = {settling:.4g}, expected <= 5"
    frame = report.to_frame()
    assert frame["passed"].tolist() == [True, True, True, False, True, True]  # 2 runs finish, 2 x 2 checks
    # A folder opened from disk is judged by the file as last run into it (the manifest's text).
    pd.testing.assert_frame_equal(orc.read_results(done / "api").checks().to_frame(), frame)


def test_the_api_reads_the_reference_before_the_runs_and_compares_as_the_cli(
        done: Path, capsys: pytest.CaptureFixture) -> None:
    other = done / "api-other.toml"
    other.write_text(SWEEP.format(name="api-other", checks='[checks.reference]\nfolder = "base"').replace(
        "[0.1, 0.3]", "[0.1, 0.2]"), encoding="utf-8")
    sweep = orc.read_sweep(other, out=done / "api-other")
    with pytest.raises(ConfigError, match=r"api-other.toml: \[checks.reference\] folder .*run 1 has plant.theta0 = "
                                          r"0.3, this file 0.2; expected a results folder of the same runs"):
        sweep.run(progress=False)
    assert not (done / "api-other").exists()  # refused before any run
    # A reference whose run 1 settled 10 % sooner: the same verdicts through the API, the CLI and the folder.
    for folder in ("api-reference", "api-same"):
        shutil.copytree(done / "base", done / folder)
    summary = _summary(done / "api-reference")
    summary.loc[1, "plant.theta.settling_time"] /= 1.1
    summary.to_parquet(done / "api-reference" / "summary.parquet", index=False)
    same = _write(done, "api-same", '[checks.reference]\nfolder = "api-reference"\nrtol = 0.05')
    report = orc.read_sweep(same, out=done / "api-same").run(progress=False).checks()
    assert main([str(same), "--out", str(done / "api-same")]) == 3
    assert str(report) in capsys.readouterr().out
    [failed] = report.failures
    assert failed.run == "run 1" and failed.bound == "<= 1" and failed.value == pytest.approx(1.1 / 1.05, rel=1e-12)
    pd.testing.assert_frame_equal(orc.read_results(done / "api-same").checks().to_frame(), report.to_frame())


def test_the_api_refuses_a_bad_checks_key_and_junit_target_naming_them(done: Path) -> None:
    with pytest.raises(ConfigError, match=r"bad-key.toml: unknown key 'maximum' in \[checks\] "
                                          r"'plant.theta.settling_time'; did you mean 'max'"):
        orc.read_sweep(_write(done, "bad-key", '[checks]\n"plant.theta.settling_time" = { maximum = 6.0 }'))
    sweep = orc.read_sweep(_write(done, "api-junit", ""), out=done / "api-junit")
    with pytest.raises(ConfigError, match=r"junit .* is a folder; expected a file name, e.g. .*checks.xml"):
        sweep.run(progress=False, junit=done)  # a folder, not a file
    with pytest.raises(TypeError, match=r"junit: expected a path"):
        sweep.run(progress=False, junit=3)
    assert not (done / "api-junit").exists()
