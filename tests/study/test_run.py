"""``uamkit study run`` / ``study report`` and the folders of other commands (issue 28):
a campaign is never replaced by another command, resume repairs bad chunks, an edited
campaign is compared by meaning, one writer at a time, and every refusal is one line.

Campaigns as data: exact spec errors, sampling properties, the report's statistics
checked against independent computations (scipy).

Campaign pieces the campaign runs use only indirectly (found by mutation testing).

Running campaigns: paired rows, divergences as rows, the re-run command, resume after
SIGKILL, local == Dask bit for bit, a dead Dask worker's chunk retried, CLI errors.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import resource
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import stats as sps

import uamkit
from uamkit import study
from uamkit.cli import main
from uamkit.output import read_manifest
from uamkit.runs import sampling
from uamkit.runs.sampling import Distribution
from uamkit.study.spec import CampaignError, parse
from uamkit.study.stats import bootstrap_mean, bootstrap_mean_difference, spearman, wilson

CAMPAIGN = """name = "folders"
scenario = "hover"
controllers = ["proposed"]
samples = 4
chunk_size = 2
[set]
duration = {duration}
[vary."payload.mass"]
distribution = "uniform"
low = 0.0
high = 0.5
"""


def write_campaign(path: Path, duration: str = "1", name: str = "folders") -> Path:
    text = CAMPAIGN.format(duration=duration).replace('"folders"', json.dumps(name))
    path.write_text(text, encoding="utf-8")
    return path


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def snapshot(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def campaign_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A complete campaign folder (two chunks), never modified: copy it."""
    root = tmp_path_factory.mktemp("campaign")
    summary = study.run(write_campaign(root / "c.toml"), root / "C")
    assert summary.status == "complete"
    return root / "C"


def copy_of(src: Path, dst: Path) -> Path:
    for p in src.rglob("*"):
        target = dst / p.relative_to(src)
        if p.is_dir():
            target.mkdir(parents=True, exist_ok=True)
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(p.read_bytes())
    return dst


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "hover", "--set", "duration=0.1"],
        [
            "sweep",
            "hover",
            "--vary",
            "payload.mass=0:0.5",
            "--samples",
            "2",
            "--set",
            "duration=0.1",
        ],
        ["reproduce"],
    ],
    ids=["run", "sweep", "reproduce"],
)
def test_a_campaign_is_never_replaced_by_another_command(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, campaign_folder: Path, argv: list[str]
) -> None:
    out = copy_of(campaign_folder, tmp_path / "C")
    before = snapshot(out)
    code, stdout, err = cli(capsys, *argv, "--out", str(out))
    kind = {"run": "a run result ('uamkit run')", "sweep": "a sweep result ('uamkit sweep')"}
    kind["reproduce"] = "a reproduction ('uamkit reproduce')"
    assert (code, stdout) == (2, "")
    assert err == (
        f"uamkit: error: output folder '{out}' holds a campaign ('uamkit study run'), not "
        f"{kind[argv[0]]}: a folder of kind 'study' is never replaced by one of kind "
        f"'{argv[0]}'; choose a new or empty folder\n"
    )
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["C"]


def test_a_run_folder_is_not_taken_for_a_campaign(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "R"
    assert cli(capsys, "run", "hover", "--set", "duration=0.1", "--out", str(out))[0] == 0
    before = snapshot(out)
    code, _, err = cli(
        capsys,
        "study",
        "run",
        str(write_campaign(tmp_path / "c.toml")),
        "--out",
        str(out),
        "--resume",
    )
    assert code == 2 and err == (
        f"uamkit: error: output folder '{out}' holds a run result ('uamkit run'), not a "
        "campaign ('uamkit study run'): a folder of kind 'run' is never replaced by one of "
        "kind 'study'; choose a new or empty folder\n"
    )
    assert snapshot(out) == before


def test_resume_recomputes_a_bad_chunk_with_a_notice(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, campaign_folder: Path
) -> None:
    out = copy_of(campaign_folder, tmp_path / "C")
    camp = write_campaign(tmp_path / "c.toml")
    chunk = out / "data" / "chunk-00001.parquet"
    chunk.write_bytes(chunk.read_bytes()[:50])
    code, _, err = cli(capsys, "study", "report", str(out))
    assert (code, err) == (2, f"uamkit: error: chunk file '{chunk}': checksum mismatch\n")
    code, stdout, err = cli(capsys, "study", "run", str(camp), "--out", str(out), "--resume")
    assert code == 0, err
    assert err == "uamkit: chunk 1: checksum mismatch, recomputing\n"
    assert "1 chunks run, 1 finished before; 4 rows" in stdout
    assert snapshot(out / "data") == snapshot(campaign_folder / "data")  # bit-identical
    assert read_manifest(out)["status"] == "complete"  # type: ignore[index]
    code, _, err = cli(capsys, "study", "report", str(out))
    assert code == 0, err


def test_an_edited_campaign_is_compared_by_meaning(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, campaign_folder: Path
) -> None:
    out = copy_of(campaign_folder, tmp_path / "C")
    same = write_campaign(tmp_path / "same.toml", duration="1.0")  # was `duration = 1`
    code, stdout, err = cli(capsys, "study", "run", str(same), "--out", str(out), "--resume")
    assert (code, err) == (0, "")
    assert "0 chunks run, 2 finished before; 4 rows" in stdout
    manifest = read_manifest(out)
    original = read_manifest(campaign_folder)
    assert manifest is not None and original is not None
    assert manifest["identity"] == original["identity"]
    assert manifest["campaign"]["set"] == original["campaign"]["set"]  # the stored form stays
    code, stdout, err = cli(capsys, "study", "run", str(same), "--out", str(out), "--resume")
    assert (code, err) == (0, "") and "0 chunks run, 2 finished before" in stdout  # again
    other = write_campaign(tmp_path / "other.toml", duration="2.0")
    before = snapshot(out)
    code, _, err = cli(capsys, "study", "run", str(other), "--out", str(out), "--resume")
    assert (code, err) == (
        2,
        f"uamkit: error: output folder '{out}' holds a different campaign ('folders'): its "
        "`set.duration` (stored 1, now 2.0) differs; choose a new folder\n",
    )
    assert snapshot(out) == before


def test_a_name_with_a_line_break_is_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    camp = write_campaign(tmp_path / "c.toml", name="two\nlines")
    code, _, err = cli(capsys, "study", "run", str(camp), "--out", str(tmp_path / "o"))
    assert (code, err) == (
        2,
        'uamkit: error: invalid value for `name`: "two\\nlines" (expected one line of text '
        "without control characters)\n",
    )
    assert not (tmp_path / "o").exists()


def test_an_output_name_too_long_is_exit_2_and_claims_nothing(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    camp = write_campaign(tmp_path / "c.toml")
    long = tmp_path / ("x" * 300)
    code, stdout, err = cli(capsys, "study", "run", str(camp), "--out", str(long))
    assert (code, stdout) == (2, "")
    assert err == (
        f"uamkit: error: output folder name '{'x' * 40}…' is too long (300 bytes; at most 221, "
        "uamkit writes temporary names beside it); choose a shorter name\n"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]


def test_a_second_writer_of_a_campaign_is_refused(tmp_path: Path) -> None:
    """Another process holds the folder's writer lock (as a running ``study run`` does):
    ``study run`` on the same folder is refused at once and writes nothing."""
    out = tmp_path / "C"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys\nfrom uamkit.output import writer_lock\n"
            f"with writer_lock({str(out)!r}):\n"
            "    print('locked', flush=True)\n    sys.stdin.readline()\n",
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout is not None and holder.stdin is not None
    camp = write_campaign(tmp_path / "c.toml")
    try:
        assert holder.stdout.readline() == "locked\n"
        proc = subprocess.run(
            [sys.executable, "-m", "uamkit.cli", "study", "run", str(camp), "--out", str(out)],
            capture_output=True,
            text=True,
            timeout=300,
        )
    finally:
        holder.stdin.close()
        holder.wait(timeout=60)
    assert (proc.returncode, proc.stdout) == (2, ""), proc.stderr
    assert proc.stderr == (
        f"uamkit: error: output folder '{out}' is being written by another uamkit process "
        f"(pid {holder.pid}); wait for it to finish, or choose another folder\n"
    )
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]  # the lock file is gone


def test_a_full_disk_during_the_report_keeps_everything(
    tmp_path: Path, campaign_folder: Path
) -> None:
    out = copy_of(campaign_folder, tmp_path / "C")
    assert main(["study", "report", str(out)]) == 0
    before = snapshot(out)

    def small_files() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (2000, 2000))

    proc = subprocess.run(
        [sys.executable, "-m", "uamkit.cli", "study", "report", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=small_files,
    )
    assert (proc.returncode, proc.stdout) == (1, ""), proc.stderr
    assert proc.stderr == (
        f"uamkit: error: writing the report into '{out}' failed: File too large; the campaign "
        "and any previous report are intact\n"
    )
    assert snapshot(out) == before
    assert sorted(os.listdir(out)) == ["data", "manifest.json", "report"]


def campaign(**changes: Any) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "name": "t",
        "scenario": "hover",
        "controllers": ["proposed", "se3"],
        "samples": 4,
        "set": {"duration": 0.5},
        "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.5}},
    }
    doc.update(changes)
    return doc


def _vary(**spec: Any) -> dict[str, Any]:
    return {"vary": {"payload.mass": spec}}


BAD: list[tuple[dict[str, Any], str]] = [
    (
        {"nme": "x"},
        "unknown field `nme` (known: name, description, scenario, set, controllers, samples, "
        "seed, method, chunk_size, vary, success, report, tune, ablation)",
    ),
    ({"samples": "ten"}, 'invalid value for `samples`: "ten" (expected an integer >= 1)'),
    ({"samples": 0}, "invalid value for `samples`: 0 (expected an integer >= 1)"),
    ({"seed": -1}, "invalid value for `seed`: -1 (expected an integer >= 0)"),
    ({"samples": True}, "invalid value for `samples`: true (expected an integer >= 1)"),
    (
        {"method": "halton"},
        'invalid value for `method`: "halton" (expected one of random, lhs, sobol)',
    ),
    (
        _vary(distribution="uniform", low=1.0, high=0.5),
        "invalid value for `vary.payload.mass.low`: 1.0 (expected <= high = 0.5)",
    ),
    (
        _vary(distribution="normal", mean=1.0, std=-0.1),
        "invalid value for `vary.payload.mass.std`: -0.1 (expected a standard deviation >= 0)",
    ),
    (
        _vary(distribution="log-uniform", low=0.0, high=1.0),
        "invalid value for `vary.payload.mass.low`: 0.0 (expected > 0 for a log-uniform "
        "distribution)",
    ),
    (
        _vary(distribution="uniform", low="a", high=1.0),
        'invalid value for `vary.payload.mass.low`: "a" (expected a finite number)',
    ),
    (
        _vary(distribution="beta", low=0.0, high=1.0),
        'invalid value for `vary.payload.mass.distribution`: "beta" (expected one of uniform, '
        "normal, log-uniform, choice)",
    ),
    (
        _vary(distribution="uniform", low=0.0, hi=1.0),
        "unknown field `vary.payload.mass.hi` (known: distribution, low, high)",
    ),
    (
        _vary(distribution="uniform", low=0.0),
        "missing field `vary.payload.mass.high` (a uniform distribution needs low, high)",
    ),
    (
        _vary(distribution="choice", values=[1, "a"]),
        "invalid value for `vary.payload.mass.values`: [1, 'a'] (expected numbers, booleans "
        "or strings, all of one kind)",
    ),
    ({"vary": {}}, "invalid value for `vary`: a table (expected at least one varied field)"),
    (
        {"controllers": ["proposed", "lqr"]},
        'invalid value for `controllers[1].type`: "lqr" (expected one of proposed, baseline, '
        "se3, pid)",
    ),
    (
        {"controllers": ["se3", {"type": "se3"}]},
        'invalid value for `controllers[1].label`: "se3" (expected a label no other '
        "controller has)",
    ),
    (
        {"success": [{"metric": "position_max", "max": "small"}]},
        'invalid value for `success[0].max`: "small" (expected a finite number)',
    ),
    (
        {"set": {"payload": {"mass": 1.0}}},
        "field `payload.mass` is both in `vary` and in `set`; a field is varied or fixed",
    ),
    (
        {"scenario": "nowhere"},
        'invalid value for `scenario`: "nowhere" (expected a shipped scenario (',
    ),
]


@pytest.mark.parametrize("changes, message", BAD)
def test_spec_errors_name_field_value_and_range(changes: dict[str, Any], message: str) -> None:
    with pytest.raises(CampaignError) as err:
        parse(campaign(**changes))
    assert str(err.value).startswith(message), str(err.value)
    assert err.value.field is not None


def test_unknown_metric_lists_the_known_ones() -> None:
    with pytest.raises(CampaignError, match=r"`success\[0\]\.metric`: \"speed\" \(expected one of"):
        parse(campaign(success=[{"metric": "speed", "max": 1.0}]))


def test_an_invalid_sampled_value_is_reported_before_anything_runs(tmp_path: Path) -> None:
    doc = campaign(vary={"payload.mass": {"distribution": "uniform", "low": -1.0, "high": -0.5}})
    with pytest.raises(
        CampaignError, match=r"^sample 0, controller proposed: .*payload\.mass"
    ) as e:
        study.run(doc, tmp_path / "out")
    assert e.value.field == "payload.mass" and e.value.expected == "a finite mass >= 0 kg"
    assert not (tmp_path / "out").exists()


def test_a_campaign_round_trips_through_its_manifest_form() -> None:
    c = parse(
        campaign(
            controllers=["proposed", {"type": "se3", "label": "se3-stiff", "gains": {"k_x": 9.0}}],
            success=[{"metric": "position_max", "max": 0.5}],
        )
    )
    again = parse(c.to_doc())
    assert again == c and again.identity() == c.identity()
    assert parse(campaign(seed=1)).identity() != c.identity()


def test_shipped_campaigns_load_by_name() -> None:
    assert {"paper-s1-payload", "gusty-wind"} <= set(study.builtin_campaigns())
    c = study.load("paper-s1-payload")
    assert c.labels == ["proposed", "baseline", "se3", "pid"] and c.samples == 200
    assert c.keys == ["payload.mass", "disturbance.torque.value[0]", "disturbance.torque.value[1]"]
    assert [(d.low, d.high) for d in c.vary] == [(0.0, 1.5), (0.0, 0.4), (0.0, 0.4)]
    assert study.load("gusty-wind").method == "sobol"


# --- sampling ---------------------------------------------------------------------


def test_latin_hypercube_has_one_sample_per_stratum_in_every_dimension() -> None:
    n = 37
    u = sampling.unit_samples(n, 4, seed=3, method="lhs")
    for j in range(4):
        assert sorted(np.floor(u[:, j] * n).astype(int).tolist()) == list(range(n))


def test_sobol_points_are_balanced_for_a_power_of_two() -> None:
    u = sampling.unit_samples(16, 2, seed=5, method="sobol")
    for j in range(2):  # 16 strata per axis: one point each
        assert sorted(np.floor(u[:, j] * 16).astype(int).tolist()) == list(range(16))
    cells = {(int(a * 4), int(b * 4)) for a, b in u}  # a (0, 4, 2)-net: one per 4 x 4 cell
    assert len(cells) == 16


@pytest.mark.parametrize("method", ["random", "lhs", "sobol"])
def test_samples_are_reproducible_by_seed(method: str) -> None:
    a = sampling.unit_samples(8, 3, seed=11, method=method)
    assert np.array_equal(a, sampling.unit_samples(8, 3, seed=11, method=method))
    assert not np.array_equal(a, sampling.unit_samples(8, 3, seed=12, method=method))
    assert a.min() >= 0.0 and a.max() < 1.0


def test_distribution_moments_are_within_their_confidence_intervals() -> None:
    n = 4000
    dists = [
        Distribution("a", "uniform", low=2.0, high=5.0),
        Distribution("b", "normal", mean=1.0, std=0.2),
        Distribution("c", "log-uniform", low=0.01, high=10.0),
        Distribution("d", "choice", values=("x", "y", "z", "w")),
    ]
    rows = sampling.draw(dists, n, seed=1, method="random")
    z = 4.0  # a 4-sigma band: fails by chance with probability ~6e-5 per check
    a = rows["a"]
    assert a.min() >= 2.0 and a.max() <= 5.0
    assert abs(a.mean() - 3.5) < z * (3.0 / math.sqrt(12)) / math.sqrt(n)
    b = rows["b"]
    assert abs(b.mean() - 1.0) < z * 0.2 / math.sqrt(n)
    assert abs(b.var(ddof=1) - 0.04) < z * 0.04 * math.sqrt(2.0 / (n - 1))
    logc = np.log(rows["c"])  # uniform on [log 0.01, log 10]
    width = math.log(10.0) - math.log(0.01)
    assert abs(logc.mean() - (math.log(0.01) + width / 2)) < z * (
        width / math.sqrt(12)
    ) / math.sqrt(n)
    counts = {v: int((rows["d"] == v).sum()) for v in "xyzw"}
    for k in counts.values():
        assert abs(k - n / 4) < z * math.sqrt(n * 0.25 * 0.75)
    # Stratified: LHS moments of a uniform are far tighter than Monte Carlo's.
    lhs = sampling.draw(dists[:1], 400, seed=1, method="lhs")["a"]
    assert abs(lhs.mean() - 3.5) < 3.0 / 400


def test_choice_keeps_the_type_of_its_values() -> None:
    d = [
        Distribution("i", "choice", values=(1, 2, 3)),
        Distribution("b", "choice", values=(True, False)),
        Distribution("f", "choice", values=(0.1, 1)),
    ]
    rows = sampling.draw(d, 10, seed=0, method="lhs")
    assert rows["i"].dtype == np.int64 and set(rows["i"]) <= {1, 2, 3}
    assert rows["b"].dtype == bool and rows["f"].dtype == np.float64


# --- statistics against scipy -------------------------------------------------------


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (57, 200), (1, 1)])
def test_wilson_interval_matches_scipy(k: int, n: int) -> None:
    p, lo, hi = wilson(k, n)
    ci = sps.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert p == k / n
    assert lo == pytest.approx(ci.low, abs=1e-12) and hi == pytest.approx(ci.high, abs=1e-12)


def test_bootstrap_intervals_agree_with_scipy() -> None:
    rng = np.random.default_rng(0)
    x = rng.exponential(2.0, 300)
    mean, lo, hi = bootstrap_mean(x, resamples=4000, seed=1)
    ref = sps.bootstrap((x,), np.mean, n_resamples=4000, method="percentile", rng=2)
    width = hi - lo
    assert mean == pytest.approx(x.mean())
    assert abs(lo - ref.confidence_interval.low) < 0.1 * width
    assert abs(hi - ref.confidence_interval.high) < 0.1 * width
    # and it is the normal-theory interval, nearly, for a mean of 300 draws
    se = x.std(ddof=1) / math.sqrt(x.size)
    assert abs(width - 2 * 1.96 * se) < 0.15 * width
    assert bootstrap_mean(x, resamples=500, seed=3) == bootstrap_mean(x, resamples=500, seed=3)
    a, b = x[:100] + 1.0, x[100:]
    d, dlo, dhi = bootstrap_mean_difference(a, b, resamples=4000, seed=4)
    ref2 = sps.bootstrap(
        (a, b),
        lambda u, v: np.mean(u) - np.mean(v),
        n_resamples=4000,
        method="percentile",
        rng=5,
    )
    assert d == pytest.approx(a.mean() - b.mean())
    assert abs(dlo - ref2.confidence_interval.low) < 0.1 * (dhi - dlo)
    assert abs(dhi - ref2.confidence_interval.high) < 0.1 * (dhi - dlo)


def test_spearman_matches_scipy_with_ties() -> None:
    rng = np.random.default_rng(4)
    x = rng.integers(0, 5, 50).astype(float)
    y = x + rng.normal(0, 2, 50)
    assert spearman(x, y) == pytest.approx(sps.spearmanr(x, y).statistic, abs=1e-12)
    fail = (y > 3).astype(float)
    assert spearman(x, fail) == pytest.approx(sps.spearmanr(x, fail).statistic, abs=1e-12)
    assert math.isnan(spearman(np.ones(5), y[:5]))


# --- the report's numbers, recomputed from the Parquet files ------------------------


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_report_numbers_match_an_independent_computation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import pandas as pd

    doc = campaign(
        scenario="paper-attitude-s1",
        samples=12,
        chunk_size=5,
        controllers=["proposed", "pid"],
        set={"duration": 2.0},
        vary={
            "payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.5},
            "disturbance.torque.value[0]": {"distribution": "uniform", "low": 0.0, "high": 0.4},
        },
        success=[{"metric": "attitude_rmse_phi", "max": 0.003}],
        report={"metrics": ["attitude_rmse_phi", "position_rmse"], "bootstrap": 500},
    )
    out = tmp_path / "c"
    study.run(doc, out)
    code, stdout, err = run_cli(capsys, "study", "report", str(out))
    assert code == 0, err
    res = __import__("json").loads((out / "report" / "report.json").read_text())
    files = sorted((out / "data").glob("chunk-*.parquet"))
    df = pd.concat([pd.read_parquet(p) for p in files], ignore_index=True)
    assert len(df) == 24 and not df.duplicated(["sample", "controller"]).any()
    roll = df["attitude_rmse_phi"]
    df["ok"] = df["error_type"].isna() & (roll <= 0.003)
    for label, g in df.groupby("controller"):
        c = res["controllers"][label]
        k = int(g["ok"].sum())
        ci = sps.binomtest(k, len(g)).proportion_ci(method="wilson")
        assert (c["runs"], c["successes"]) == (len(g), k)
        assert c["success_ci"][0] == pytest.approx(ci.low) and c["success_ci"][1] == pytest.approx(
            ci.high
        )
        assert f"{label}: success {k}/{len(g)}" in stdout
    wide = df.pivot(index="sample", columns="controller", values="attitude_rmse_phi")
    d = (wide["pid"] - wide["proposed"]).to_numpy()
    paired = res["paired"]["pid"]["attitude_rmse_phi"]
    assert paired["pairs"] == 12 and paired["mean"] == pytest.approx(d.mean(), rel=1e-12)
    assert paired["ci"][0] <= d.mean() <= paired["ci"][1]
    sens = {(s["field"], s["controller"]): s for s in res["sensitivity"]}
    # the primary metric: the first criterion's is an own-reference attitude metric,
    # which ranks nothing, so the first report metric that is not one (its largest axis)
    assert res["primary_metric"] == "position_rmse"
    primary = df[["position_rmse_x", "position_rmse_y", "position_rmse_z"]].max(axis=1)
    g = df[df["controller"] == "pid"]
    for key in doc["vary"]:
        rho = sps.spearmanr(g[key], primary[g.index]).statistic
        assert sens[(key, "pid")]["rho_metric"] == pytest.approx(rho, abs=1e-12)
        fail = ~g["ok"]
        if 0 < fail.sum() < len(g):
            rho_f = sps.spearmanr(g[key], fail.astype(float)).statistic
            assert sens[(key, "pid")]["rho_failure"] == pytest.approx(rho_f, abs=1e-12)
            diff = g[key][fail].mean() - g[key][~fail].mean()
            assert sens[(key, "pid")]["mean_difference"]["mean"] == pytest.approx(diff)
    assert 0 < res["controllers"]["pid"]["successes"] < 12  # both branches above ran
    # the roll torque drives the failures (the roll-error criterion)
    assert sens[("disturbance.torque.value[0]", "pid")]["rho_failure"] > 0.8
    # over 2 s the payload mass (the start-up's sag) orders the position error
    assert abs(sens[("payload.mass", "pid")]["rho_metric"]) > 0.9
    assert sum(res["controllers"][c]["successes"] for c in ("pid", "proposed")) < 24
    assert (out / "report" / "metrics-box.png").stat().st_size > 0
    assert (out / "report" / "metrics-ecdf.png").stat().st_size > 0
    md = (out / "report" / "report.md").read_text()
    assert (
        "Wilson" in md and "bootstrap" in md and "uamkit run paper-attitude-s1 --controller" in md
    )


@pytest.mark.parametrize(
    "name",
    ["uamkit.study", "uamkit.study.spec", "uamkit.runs.sampling", "uamkit.runs.metrics"]
    + ["uamkit.study.stats", "uamkit.study.ranking"],
)
def test_docstring_examples(name: str) -> None:
    import doctest
    import importlib

    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 1 and result.failed == 0


def test_base_scenario_applies_every_fixed_setting_and_keeps_the_controller() -> None:
    c = parse(
        {
            "name": "t",
            "scenario": "hover",
            "controllers": ["se3"],
            "samples": 2,
            "set": {"duration": 0.75, "payload": {"mass": 0.25}, "controller": {"tau_d": 0.07}},
            "vary": {"payload.t_grasp": {"distribution": "uniform", "low": 0.0, "high": 0.5}},
        }
    )
    plain = uamkit.load_scenario("hover").to_dict()
    got = c.base_scenario().to_dict()
    assert got["duration"] == 0.75
    assert got["payload"]["mass"] == 0.25
    assert got["controller"]["tau_d"] == 0.07
    # the controller type is the scenario's own (the campaign's controllers are applied
    # per sample), and nothing else moved
    assert got["controller"]["type"] == plain["controller"]["type"]
    for table in ("plant", "arm", "initial", "rates", "trajectory"):
        assert got[table] == plain[table], table


def s1(**changes: Any) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "name": "s1-small",
        "scenario": "paper-attitude-s1",
        "controllers": [
            "proposed",
            "baseline",
            {"type": "se3", "label": "se3-soft", "gains": {"k_x": 4.0}},
        ],
        "samples": 6,
        "chunk_size": 2,
        "seed": 3,
        "set": {"duration": 1.0},
        "vary": {
            "payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.5},
            "disturbance.torque.value[0]": {"distribution": "uniform", "low": 0.0, "high": 0.4},
        },
        "success": [{"metric": "attitude_rmse_phi", "max": 0.003}],
    }
    doc.update(changes)
    return doc


def chunk_digests(folder: Path) -> dict[str, str]:
    doc = read_manifest(folder)
    assert doc is not None
    return {k: v["sha256"] for k, v in doc["chunks"].items()}


def test_every_controller_sees_the_same_parameter_rows(tmp_path: Path) -> None:
    summary = study.run(s1(), tmp_path / "c")
    assert (summary.rows, summary.chunks_run, summary.status) == (18, 3, "complete")
    _, cols = study.read_rows(tmp_path / "c")
    assert cols["sample"].tolist() == [i for i in range(6) for _ in range(3)]
    assert cols["controller"].tolist() == ["proposed", "baseline", "se3-soft"] * 6
    for key in ("payload.mass", "disturbance.torque.value[0]"):
        table = cols[key].reshape(6, 3)
        assert (table == table[:, :1]).all()  # identical across the controllers
        assert len(set(table[:, 0])) == 6
    # every row equals a direct simulation of its sample (gains included)
    for i in (0, 5):
        r = uamkit.simulate(
            "paper-attitude-s1",
            "se3",
            duration=1.0,
            controller__k_x=4.0,
            payload__mass=float(cols["payload.mass"][3 * i]),
            disturbance__torque__value=[
                float(cols["disturbance.torque.value[0]"][3 * i]),
                0.25,
                0.1,
            ],
        )
        assert cols["attitude_rmse_phi"][3 * i + 2] == r.summary()["attitude_rmse"][0]


def test_a_diverging_sample_is_a_row_with_its_error(tmp_path: Path) -> None:
    doc = {
        "name": "div",
        "scenario": "hover",
        "controllers": ["proposed"],
        "samples": 6,
        "method": "random",
        "seed": 1,
        "set": {"duration": 2.0},
        "vary": {"controller.epsilon": {"distribution": "choice", "values": [0.1, 1e-5]}},
    }
    summary = study.run(doc, tmp_path / "d")
    _, cols = study.read_rows(tmp_path / "d")
    bad = cols["controller.epsilon"] == 1e-5
    assert summary.status == "complete" and 0 < bad.sum() < 6 and summary.failed == bad.sum()
    assert (cols["error_type"][bad] == "DivergenceError").all()
    assert all(
        "diverged" in str(e) and not str(e).startswith("scenario #") for e in cols["error"][bad]
    )
    assert all(e is None for e in cols["error"][~bad])
    assert np.isnan(cols["position_rmse_x"][bad]).all()
    assert np.isfinite(cols["position_rmse_x"][~bad]).all()
    study.write_report(tmp_path / "d")
    res = json.loads((tmp_path / "d" / "report" / "report.json").read_text())
    c = res["controllers"]["proposed"]
    assert c["failed"] == bad.sum() and c["successes"] == 6 - bad.sum()
    assert res["worst"][0]["error"] is not None  # failures rank first


def test_the_rerun_command_reproduces_the_row(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uamkit.cli import build_parser
    from uamkit.cli.scenario_args import scenario_from_args
    from uamkit.study.report import analyse

    study.run(s1(samples=2), tmp_path / "c")
    doc, cols = study.read_rows(tmp_path / "c")
    res = analyse(study.parse(doc["campaign"]), cols)
    assert len(res["worst"]) == 5
    for n, w in enumerate(res["worst"]):
        argv = shlex.split(w["command"])
        assert argv[:2] == ["uamkit", "run"]
        row = int(
            np.flatnonzero(
                (cols["sample"] == w["sample"]) & (cols["controller"] == w["controller"])
            )[0]
        )
        if n == 0:  # the whole command, as a user runs it
            out = tmp_path / "rerun"
            code, _, err = cli(capsys, *argv[1:], "--out", str(out))
            assert code == 0, err
            summary = json.loads((out / "summary.json").read_text())["summary"]
        else:  # the command's own parsing (uamkit run's scenario_from_args), then a run
            args = build_parser().parse_args(argv[1:])
            summary = uamkit.simulate(scenario_from_args(args)).summary()
        for axis, name in enumerate(["phi", "theta", "psi"]):
            assert summary["attitude_rmse"][axis] == cols[f"attitude_rmse_{name}"][row]
        assert summary["position_max"][2] == cols["position_max_z"][row]
        assert summary["thrust_rms"] == cols["thrust_rms"][row]


@pytest.mark.subprocess
def test_resume_after_sigkill_finishes_without_duplicates(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    camp = tmp_path / "camp.toml"
    camp.write_text(
        "\n".join(
            [
                'name = "kill"',
                'scenario = "paper-attitude-s1"',
                'controllers = ["proposed", "pid"]',
                "samples = 24",
                "chunk_size = 2",
                "seed = 9",
                "[set]",
                "duration = 4.0",
                '[vary."payload.mass"]',
                'distribution = "uniform"',
                "low = 0.0",
                "high = 1.5",
            ]
        )
        + "\n"
    )
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-m", "uamkit.cli", "study", "run", str(camp), "--out", str(out)]
        + ["--workers", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 60
    done_at_kill = 0
    while time.monotonic() < deadline:
        doc = read_manifest(out)
        if doc is not None and len(doc["chunks"]) >= 2:
            os.kill(proc.pid, signal.SIGKILL)
            done_at_kill = len(doc["chunks"])
            break
        time.sleep(0.01)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read() if proc.stderr else ""
    doc = read_manifest(out)
    assert doc is not None and doc["status"] == "incomplete" and len(doc["chunks"]) < 12
    assert len(doc["chunks"]) >= done_at_kill
    # the report of an incomplete campaign covers its finished chunks and says so
    study.write_report(out)
    assert "**The campaign is incomplete" in (out / "report" / "report.md").read_text()
    # without --resume the folder is refused, naming what is in it
    code, _, err = cli(capsys, "study", "run", str(camp), "--out", str(out))
    assert code == 2 and "pass --resume" in err and err.count("\n") == 1
    code, stdout, err = cli(capsys, "study", "run", str(camp), "--out", str(out), "--resume")
    assert code == 0, err
    assert f"{len(doc['chunks'])} finished before" in stdout
    final = read_manifest(out)
    assert final is not None and final["status"] == "complete" and len(final["chunks"]) == 12
    _, cols = study.read_rows(out)
    pairs = list(zip(cols["sample"].tolist(), cols["controller"].tolist(), strict=True))
    assert len(pairs) == 48 and len(set(pairs)) == 48
    assert sorted(p.name for p in (out / "data").iterdir()) == [
        f"chunk-{i:05d}.parquet" for i in range(12)
    ]
    # the same bytes as an uninterrupted run
    study.run(camp, tmp_path / "whole")
    assert chunk_digests(out) == chunk_digests(tmp_path / "whole")
    # resuming a complete campaign runs nothing; new success criteria are recorded
    edited = study.load(camp).to_doc()
    edited["success"] = [{"metric": "thrust_rms", "max": 0.0}]
    again = study.run(edited, out, resume=True)
    assert (again.chunks_run, again.chunks_skipped) == (0, 12)
    assert chunk_digests(out) == chunk_digests(tmp_path / "whole")
    study.write_report(out)
    res = json.loads((out / "report" / "report.json").read_text())
    assert res["criteria"] == [{"metric": "thrust_rms", "max": 0.0}]
    assert res["controllers"]["pid"]["successes"] == 0
    # a different campaign is refused
    with pytest.raises(uamkit.UamkitError, match="holds a different campaign"):
        study.run(camp, out, resume=True, samples=25)


def test_local_and_dask_are_bit_identical(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster

    doc = s1()
    study.run(doc, tmp_path / "local")
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0"
        ) as cluster,
        Client(cluster) as client,
    ):
        s = study.run(doc, tmp_path / "dask", backend="dask", client=client)
    assert s.status == "complete"
    assert chunk_digests(tmp_path / "local") == chunk_digests(tmp_path / "dask")
    _, a = study.read_rows(tmp_path / "local")
    _, b = study.read_rows(tmp_path / "dask")
    for key in a:
        assert np.array_equal(a[key], b[key], equal_nan=a[key].dtype.kind == "f"), key


class KillOnce:
    """A worker plugin that kills its worker process when a chunk starts executing, once
    (the marker file is removed by the first worker that sees it)."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def setup(self, worker: Any) -> None:
        pass

    def teardown(self, worker: Any) -> None:
        pass

    def transition(self, key: Any, start: str, finish: str, **kwargs: Any) -> None:
        if finish == "executing" and "-chunk-" in str(key):
            try:
                os.unlink(self.marker)
            except FileNotFoundError:
                return
            os._exit(1)


@pytest.mark.subprocess
def test_a_dead_workers_chunk_is_retried(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster, WorkerPlugin

    class Plugin(KillOnce, WorkerPlugin):
        pass

    doc = s1(samples=4)
    study.run(doc, tmp_path / "local")
    marker = tmp_path / "kill-me"
    marker.write_text("")
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster,
        Client(cluster) as client,
    ):
        client.register_plugin(Plugin(str(marker)))
        s = study.run(doc, tmp_path / "dask", backend="dask", client=client)
    assert not marker.exists()  # a worker died mid-chunk
    assert s.status == "complete" and s.chunks_run == 2
    assert chunk_digests(tmp_path / "local") == chunk_digests(tmp_path / "dask")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["study", "run", "nope", "--out", "X"], "unknown campaign 'nope' (shipped: gusty-wind"),
        (
            ["study", "run", "gusty-wind", "--out", "X", "--scheduler", "tcp://h:1"],
            "--scheduler needs --backend dask",
        ),
        (
            ["study", "run", "gusty-wind", "--out", "X", "--chunk-size", "0"],
            "--chunk-size must be an integer >= 1, got 0",
        ),
        (
            ["study", "run", "gusty-wind", "--out", "X", "--backend", "spark"],
            "invalid choice: 'spark'",
        ),
        (["study", "report", "missing-folder"], "campaign folder 'missing-folder' not found"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(
    argv: list[str],
    message: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = cli(capsys, *argv)
    assert code == 2 and err.startswith("uamkit: error: ") and message in err, err
    assert err.count("\n") == 1
    assert not (tmp_path / "X").exists()


def test_cli_bad_campaign_file_and_unreachable_scheduler(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "b"\nscenario = "hover"\ncontrollers = ["proposed"]\nsamples = 2\n'
        '[vary."payload.mass"]\ndistribution = "normal"\nmean = 0.5\nstd = -1.0\n'
    )
    code, _, err = cli(capsys, "study", "run", str(bad), "--out", str(tmp_path / "o"))
    assert code == 2 and err == (
        "uamkit: error: invalid value for `vary.payload.mass.std`: -1.0 "
        "(expected a standard deviation >= 0)\n"
    )
    code, _, err = cli(
        capsys,
        "study",
        "run",
        "gusty-wind",
        "--out",
        str(tmp_path / "o"),
        "--backend",
        "dask",
        "--scheduler",
        "tcp://127.0.0.1:9",
        "--connect-timeout",
        "1",
        "--samples",
        "2",
    )
    assert (
        code == 2
        and err.startswith("uamkit: error: cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'")
        and err.count("\n") == 1
    )
    assert not (tmp_path / "o").exists()  # nothing written
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("mine")
    code, _, err = cli(capsys, "study", "run", "gusty-wind", "--out", str(tmp_path / "foreign"))
    assert code == 2 and "holds files uamkit did not write (notes.txt)" in err
    assert (tmp_path / "foreign" / "notes.txt").read_text() == "mine"


@pytest.mark.subprocess
def test_cli_run_report_and_list(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, stdout, _ = cli(capsys, "study", "list")
    assert code == 0 and stdout.startswith("gusty-wind") and "paper-s1-payload" in stdout
    out = tmp_path / "p"
    run = ["study", "run", "paper-s1-payload", "--out", str(out), "--samples", "4"]
    code, stdout, err = cli(capsys, *run, "--chunk-size", "2")
    assert code == 0, err
    assert "2 chunks run; 16 rows" in stdout and "status complete" in stdout
    code, stdout, err = cli(capsys, "study", "report", str(out), "--animate-worst")
    assert code == 0, err
    assert "proposed: success" in stdout and "pid: success" in stdout
    report = out / "report"
    assert {
        "report.md",
        "report.json",
        "metrics-box.png",
        "metrics-ecdf.png",
        "worst.gif",
        "manifest.json",
    } <= {p.name for p in report.iterdir()}
    assert "![worst.gif](worst.gif)" in (report / "report.md").read_text()
    # a second report replaces the first, and the campaign can still be resumed
    assert cli(capsys, "study", "report", str(out))[0] == 0
    assert not (report / "worst.gif").exists()
    assert cli(capsys, *run, "--chunk-size", "2", "--resume")[0] == 0


def test_readme_campaign_commands_parse() -> None:
    """The README's campaign commands (run by hand, too slow for CI) are valid CLI calls."""
    import re

    from uamkit.cli import build_parser

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Campaigns", 1)[1].split("\n## ", 1)[0]
    block = re.findall(r"```bash\n(.*?)```", section, flags=re.S)[0]
    commands = []
    for line in block.splitlines():
        line = line.split("#", 1)[0].strip()
        if "uamkit study" in line and not line.startswith("diff"):
            argv = shlex.split(line[line.index("uamkit study") :])
            commands.append(build_parser().parse_args(argv[1:]))
    assert [c.study_command for c in commands] == ["run", "run", "run", "report"]
    assert commands[1].resume and commands[2].backend == "dask"
    assert {c.campaign for c in commands[:3]} == {"paper-s1-payload"}


def test_a_full_disk_keeps_the_finished_chunks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import errno

    from uamkit.study import storage

    real = storage.write_atomic
    written: list[str] = []

    def full_after_two(path: str | Path, data: str | bytes) -> Path:
        if str(path).endswith(".parquet"):
            written.append(str(path))
            if len(written) == 2:
                raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, data)

    camp = tmp_path / "c.toml"
    camp.write_text(
        'name = "disk"\nscenario = "hover"\ncontrollers = ["proposed"]\nsamples = 6\n'
        'chunk_size = 2\n[set]\nduration = 0.5\n[vary."payload.mass"]\n'
        'distribution = "uniform"\nlow = 0.0\nhigh = 1.0\n'
    )
    out = tmp_path / "o"
    monkeypatch.setattr(storage, "write_atomic", full_after_two)
    code, _, err = cli(capsys, "study", "run", str(camp), "--out", str(out))
    assert code == 1 and err == (
        "uamkit: error: writing the campaign failed: No space left on device; the finished "
        "chunks are kept (continue with --resume)\n"
    )
    doc = read_manifest(out)
    assert doc is not None and list(doc["chunks"]) == ["0"] and doc["status"] == "incomplete"
    assert sorted(p.name for p in (out / "data").iterdir()) == ["chunk-00000.parquet"]
    monkeypatch.setattr(storage, "write_atomic", real)
    code, stdout, err = cli(capsys, "study", "run", str(camp), "--out", str(out), "--resume")
    assert code == 0 and "2 chunks run, 1 finished before" in stdout, err
    study.run(camp, tmp_path / "whole")
    assert chunk_digests(out) == chunk_digests(tmp_path / "whole")
