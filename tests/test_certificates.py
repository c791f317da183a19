"""Proof certificates: keyed by the normalised spec, replayed by re-execution, never trusted.

Replays run with a zero search budget, so a check can only come out PROVED through
the certificate's re-executed steps (no test here depends on the search finishing).
"""
from __future__ import annotations

import copy
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp

from isval_sym import certificate
from isval_sym.budget import Budget
from isval_sym.derive import derive
from isval_sym.model import CheckResult, SpecReport
from isval_sym.prove import ProveOptions, prove_spec
from isval_sym.spec import load_spec
from isval_sym.symbolic.core import OPS_LIMITS, Runner, apply_strategy_gated, gated

ROOT = Path(__file__).resolve().parents[1]
GOOD = ROOT / "specs" / "uniform_cone.yaml"
BROKEN = ROOT / "specs" / "broken" / "uniform_cone_sign_flip.yaml"   # same map, pdf negated
GOOD_CERT = ROOT / "specs" / ".proofs" / "uniform_cone.json"


def _install(tmp_path: Path, spec: Path, cert: dict | None = None) -> Path:
    """Copy ``spec`` into tmp_path, with ``cert`` as its certificate (key left as given)."""
    dst = tmp_path / spec.name
    shutil.copy(spec, dst)
    if cert is not None:
        (tmp_path / ".proofs").mkdir(exist_ok=True)
        (tmp_path / ".proofs" / (spec.stem + ".json")).write_text(certificate.dumps(cert))
    return dst


def _good_cert() -> dict:
    return json.loads(GOOD_CERT.read_text())


def _rekeyed(cert: dict, spec_path: Path) -> dict:
    """``cert`` relabelled with the key of another spec (as an attacker or a careless copy would)."""
    out = copy.deepcopy(cert)
    out["key"] = certificate.key(load_spec(str(spec_path)))
    return out


def _replay_all(spec_path: Path, cert: Path | None = None) -> tuple[certificate.Session, dict[str, CheckResult]]:
    """Every symbolic check of the spec (or of the certificate's mixture branch) through a
    Session with no search budget."""
    spec, s = _certified(spec_path, cert)
    deriv = derive(spec)
    nil = Budget(0.0)
    res = {"identity": s.prove_identity(spec, deriv, nil), "sign": s.prove_sign(spec, deriv, nil),
           "normalisation": s.prove_normalisation(spec, nil), "inverse": s.prove_inverse(spec, nil)}
    return s, res


def _spec_file(cert: Path) -> Path:
    """The spec a certificate belongs to: <stem>.yaml, or <mixture>.yaml for <mixture>.<branch>.json."""
    return cert.parent.parent / (cert.stem.split(".")[0] + ".yaml")


def _certified(spec_path: Path, cert: Path | None = None) -> tuple:
    """(the single-map spec the certificate keys, its Session): the spec itself; for a multi-lobe
    spec the whole sampler (its own certificate) or the branch named by the certificate."""
    from isval_sym.mixture import Mixture, branch_spec, flat_spec
    from isval_sym.mixture_prove import BranchSession, branch_certificate_path
    spec = load_spec(str(spec_path))
    if not isinstance(spec, Mixture):
        return spec, certificate.Session(spec)
    if cert is None or "." not in cert.stem:
        flat = flat_spec(spec)
        return flat, certificate.Session(flat)
    (i,) = [i for i in range(len(spec.branches)) if branch_certificate_path(spec, i) == str(cert)]
    b = branch_spec(spec, i)
    return b, BranchSession(b, "use", str(cert))


# ---------------------------------------------------------------- key and format

def test_bundled_certificates_match_their_specs() -> None:
    """Every committed certificate is current (the equivalent of ``isval prove --check-proofs`` keys)."""
    certs = sorted((ROOT / "specs").glob("**/.proofs/*.json"))
    assert len(certs) >= 15
    for c in certs:
        spec = _spec_file(c)
        assert spec.is_file(), c
        doc = certificate.load(str(c))
        assert doc is not None and doc["key"] == certificate.key(_certified(spec, c)[0]), c
        assert c.read_text() == certificate.dumps(doc), f"{c}: bytes not canonical"


def test_key_ignores_formatting_but_not_math(tmp_path: Path) -> None:
    text = GOOD.read_text()
    a = tmp_path / "a.yaml"
    a.write_text(text)
    b = tmp_path / "b.yaml"
    b.write_text("# a comment\n" + text.replace("pdf: 1/(2*pi*(1 - cos_theta_max))",
                                              "pdf:   1/(2*pi*(1-cos_theta_max))"))
    c = tmp_path / "c.yaml"
    c.write_text(text.replace("cos_theta_max: [0.05, 0.95]", "cos_theta_max: [0.05, 0.9]"))
    ka, kb, kc = (certificate.spec_hash(load_spec(str(p))) for p in (a, b, c))
    assert ka == kb
    assert ka != kc


def test_stale_certificate_is_not_replayed(tmp_path: Path) -> None:
    cert = _good_cert()
    cert["key"]["sympy"] = "0.0"
    spec = load_spec(str(_install(tmp_path, GOOD, cert)))
    s = certificate.Session(spec)
    assert s.stale and s.recorded == {}


# ---------------------------------------------------------------- replay

def test_good_certificate_replays_every_check(tmp_path: Path) -> None:
    s, res = _replay_all(_install(tmp_path, GOOD, _good_cert()))
    for name, r in res.items():
        assert r is not None and r.status == "PROVED", (name, r and r.message)
        assert r.method == "symbolic (certificate replay)"
        assert r.evidence["certificate"] == certificate.REPLAYED
    assert res["identity"].evidence["form"] == "squared"
    assert "0 < u1 < 1" in res["identity"].evidence["assumptions"]
    # replaying reproduces the certificate byte for byte
    assert certificate.dumps(s.document()) == GOOD_CERT.read_text()


def test_good_certificate_copied_onto_broken_spec_never_proves_it(tmp_path: Path) -> None:
    """uniform_cone's certificate relabelled for the sign-flipped pdf: the sign and the
    integral are re-checked on the broken spec and fail to replay."""
    _, res = _replay_all(_install(tmp_path, BROKEN, _rekeyed(_good_cert(), BROKEN)))
    for name in ("sign", "normalisation"):
        assert res[name].status == "UNKNOWN", name
        assert res[name].evidence["certificate"] == certificate.FAILED
        assert "certificate failed to replay" in res[name].message


@pytest.mark.slow
def test_broken_spec_with_good_certificate_is_failed_loudly(tmp_path: Path) -> None:
    rep = prove_spec(load_spec(str(_install(tmp_path, BROKEN, _rekeyed(_good_cert(), BROKEN)))),
                     ProveOptions(timeout=0.0))
    assert rep.verdict == "FAILED"
    assert certificate.problems([rep]), "the failed replay must be reported"
    by = {c.check: c for c in rep.checks}
    assert "certificate failed to replay" in by["normalisation"].message


@pytest.mark.parametrize("tamper", ["vacuous", "strategy", "variant", "extra_branch", "form", "how"])
def test_tampered_identity_step_is_not_proved(tmp_path: Path, tamper: str) -> None:
    cert = _good_cert()
    br = cert["checks"]["identity"]["branches"]
    if tamper == "vacuous":
        br[0]["step"] = {"kind": "vacuous"}
    elif tamper == "strategy":
        br[0]["step"] = {"kind": "zero", "variant": "raw", "strategy": "__import__('os')"}
    elif tamper == "variant":
        br[0]["step"]["variant"] = "forced"
    elif tamper == "extra_branch":
        br.append({"condition": "u1 < 1/2", "step": {"kind": "vacuous"}})
    elif tamper == "form":
        cert["checks"]["identity"]["form"] = "direct"
    else:
        br[0]["step"]["how"] = "det J"
    spec = load_spec(str(_install(tmp_path, GOOD, cert)))
    res = certificate.Session(spec).prove_identity(spec, derive(spec), Budget(0.0))
    assert res.status != "PROVED"
    assert res.evidence["certificate"] == certificate.FAILED
    assert res.message.startswith("certificate failed to replay")


def test_replays_run_before_the_search_budget_starts(tmp_path: Path, monkeypatch) -> None:
    """With --write-proofs a check whose replay fails is searched afresh: the replay's CPU
    (here made 1 s longer) is spent before the step's budget starts, so the search gets its
    whole slice (it once got the slice minus every replay of the spec)."""
    import time
    from isval_sym.prove import SLICES, ProveContext
    from isval_sym.results import CheckName
    cert = _good_cert()
    cert["checks"]["identity"]["branches"][0]["step"] = {"kind": "vacuous"}     # fails to replay
    spec = load_spec(str(_install(tmp_path, GOOD, cert)))
    deriv = derive(spec)
    real = certificate.replay_all

    def slow_replay(*args, **kwargs):
        t = time.process_time()
        while time.process_time() - t < 1.0:
            pass
        return real(*args, **kwargs)
    left: list[float] = []

    def search(spec, deriv, budget: Budget) -> CheckResult:     # what the session searches with
        left.append(budget.remaining())
        return CheckResult(check=CheckName.IDENTITY, status="UNKNOWN", method="symbolic")
    monkeypatch.setattr(certificate, "replay_all", slow_replay)
    monkeypatch.setattr(certificate.symbolic, "prove_identity", search)
    opts = ProveOptions(timeout=8.0, proofs="write")
    ctx = ProveContext(spec, deriv, opts, certificate.Session(spec, "write", 30.0, deriv))
    res = ctx.symbolic(CheckName.IDENTITY, lambda b: ctx.prover.prove_identity(spec, deriv, b))
    assert res.evidence["certificate"] == certificate.FAILED       # replayed, failed, searched
    assert left[0] > SLICES[CheckName.IDENTITY] * opts.timeout - 0.5, left


def test_tampered_sign_and_inverse_steps_are_not_proved(tmp_path: Path) -> None:
    cert = _good_cert()
    cert["checks"]["sign"]["parts"]["pdf"] = ["vacuous"]
    cert["checks"]["inverse"]["units"] = cert["checks"]["inverse"]["units"][:1]
    cert["checks"]["normalisation"]["integral"] = "Integer(1)"
    _, res = _replay_all(_install(tmp_path, GOOD, cert))
    for name in ("sign", "inverse", "normalisation"):
        assert res[name].status == "UNKNOWN", name
        assert res[name].evidence["certificate"] == certificate.FAILED


def test_problems_lists_missing_stale_and_failed() -> None:
    def rep(state: str | None) -> SpecReport:
        ev = {} if state is None else {"certificate": state}
        return SpecReport(path=f"{state}.yaml", name="x", verdict="PROVED", assumptions=[],
                          checks=[CheckResult(check="identity", status="PROVED", method="m", evidence=ev)])
    out = certificate.problems([rep(s) for s in (None, certificate.REPLAYED, certificate.MISSING,
                                                 certificate.STALE, certificate.FAILED)])
    assert [line.split(":")[0] for line in out] == ["missing.yaml", "stale.yaml", "failed to replay.yaml"]


# ---------------------------------------------------------------- deterministic budgets

def test_size_limit_skips_deterministically_and_says_so() -> None:
    x = sp.Symbol("x")
    big = sum(sp.sin(k * x) ** 2 for k in range(1, 400))
    assert sp.count_ops(big) > OPS_LIMITS["simplify"]
    run = Runner(Budget(10.0))
    st, val = run.run("simplify", 5.0, gated, "simplify", big, {}, sp.simplify, big)
    assert (st, val) == ("skipped", None)
    assert run.tried[-1]["ended_by"] == f"size limit (count_ops {sp.count_ops(big)} > {OPS_LIMITS['simplify']})"
    assert run.tried[-1]["outcome"] == "skipped" and run.tried[-1]["count_ops"] == sp.count_ops(big)


def test_small_input_runs_and_records_its_size() -> None:
    x = sp.Symbol("x")
    e = sp.sin(x) ** 2 + sp.cos(x) ** 2
    run = Runner(Budget(30.0))
    st, val = run.run("simplify", 30.0, gated, "simplify", e, {}, sp.simplify, e)
    assert (st, val) == ("ok", 1)
    assert run.tried[-1]["count_ops"] == sp.count_ops(e) and "ended_by" not in run.tried[-1]
    st, (val, size) = run.run("trigsimp", 30.0, apply_strategy_gated, e, "raw", "trigsimp", {}, ())
    assert (st, val, size) == ("ok", 1, 0) and run.tried[-1]["count_ops"] == sp.count_ops(e)


def test_the_size_is_measured_in_the_child_and_not_once_the_budget_is_spent() -> None:
    """The substitution and count_ops of a large residual take seconds: they run in the
    attempt's child, under its CPU limit, and not at all once the budget is spent (they
    once ran in the searching process, before the budget was looked at)."""
    x = sp.Symbol("x")
    big = sum(sp.sin(k * x) ** 2 for k in range(1, 400))
    run = Runner(Budget(0.0))
    st, val = run.run("simplify", 5.0, gated, "simplify", big, {}, sp.simplify, big)
    assert (st, val) == ("timeout", None)
    assert "0 s CPU budget spent" in run.tried[-1]["ended_by"] or "budget of 0 s spent" in run.tried[-1]["ended_by"]
    assert "count_ops" not in run.tried[-1] and run.tried[-1]["seconds"] == 0.0


def _spin() -> None:
    while True:
        pass


def _sleep() -> None:
    import time
    time.sleep(60)


def test_cpu_limit_end_is_named() -> None:
    run = Runner(Budget(10.0))
    st, _ = run.run("spin", 0.2, _spin)
    assert st == "timeout"
    assert run.tried[-1]["ended_by"] == "cpu time 0.2 s"


def test_wall_clock_end_of_a_child_that_stops_using_cpu_is_named() -> None:
    run = Runner(Budget(10.0))
    st, _ = run.run("sleep", 0.2, _sleep)
    assert st == "timeout"
    assert run.tried[-1]["ended_by"].startswith("wall clock ") and "backstop of 0.2 s CPU" in run.tried[-1]["ended_by"]


@pytest.mark.slow
def test_check_proofs_exits_1_on_a_certificate_that_does_not_replay(tmp_path: Path) -> None:
    from isval_sym.cli import main
    cert = _good_cert()
    cert["checks"]["sign"]["parts"]["pdf"] = ["vacuous"]
    spec = _install(tmp_path, GOOD, cert)
    assert main(["prove", str(spec), "--check-proofs", "--quiet", "--jobs", "1", "--timeout", "0"]) == 1


def _branch_suffix(label: str) -> str:
    """The file-name form of a branch label (``mixture_prove.branch_certificate_path``)."""
    return "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in label)


def _checks_of(report: dict, cert: Path) -> dict[str, dict]:
    """The checks of a library report that a certificate keys: the spec's own (no branch), or
    those of the mixture branch named by ``<mixture>.<branch>.json``."""
    want = cert.stem.split(".", 1)[1] if "." in cert.stem else None
    out = {}
    for c in report["checks"]:
        branch = (c.get("evidence") or {}).get("branch")
        label = branch[branch.index("(") + 1:-1] if branch else None
        if (want is None and label is None) or (want is not None and label is not None
                                                and _branch_suffix(label) == want):
            out[c["check"]] = c
    return out


@pytest.mark.parametrize("cert", sorted((ROOT / "specs").glob("**/.proofs/*.json")), ids=lambda p: p.stem)
def test_every_bundled_certificate_replays(cert: Path, library_reports: dict) -> None:
    """Each committed certificate reproduces every check it records, in the session's run of
    ``isval prove specs/ --check-proofs`` (``conftest.library``: no search behind a replay)."""
    doc = certificate.load(str(cert))
    assert doc is not None
    report = library_reports[str(_spec_file(cert).relative_to(ROOT))]
    checks = _checks_of(report, cert)
    for name in doc["checks"]:
        assert name in checks, (name, sorted(checks))
        ev = checks[name].get("evidence") or {}
        assert ev.get("certificate") == certificate.REPLAYED, (name, checks[name].get("message"))


def test_spec_hash_does_not_depend_on_what_the_process_built_before(tmp_path: Path) -> None:
    """Equal symbols built earlier with other stated assumptions (``positive`` alone vs
    ``real, positive``), and sums built earlier in another order, come back from sympy's
    cache: the key must not see them (a certificate went stale in the full suite)."""
    spec = tmp_path / "hashme.yaml"
    spec.write_text("name: hashme\ndescription: x = u^(1/(1+qq7))\ninputs: [u]\nparams:\n  qq7: [1/10, 2]\n"
                    "output:\n  - x: u**(1/(1 + qq7))\nmeasure: lebesgue\npdf: (1 + qq7)*x**qq7\n"
                    "support:\n  domain: box\n  box: {x: [0, 1]}\n")
    code = ("import sys, sympy as sp\n{pre}\nfrom isval_sym.spec import load_spec\n"
            "from isval_sym.certificate import spec_hash\nprint(spec_hash(load_spec(sys.argv[1])))\n")
    pre = ("q = sp.Symbol('qq7', positive=True); u = sp.Symbol('u', positive=True)\n"
           "e = [1 + q, (1 + q) * u ** q, u ** (1 / (1 + q)), sp.Add(q, 1, evaluate=False) * u ** q]")
    hashes = [subprocess.run([sys.executable, "-c", code.format(pre=p), str(spec)], capture_output=True,
                             text=True, check=True).stdout for p in ("", pre)]
    assert hashes[0] == hashes[1] and len(hashes[0].strip()) == 64


# certificates whose records carry the kinds a rewrite could drop: linear cuts, the image
# route, the inverse side, per-cell resolution, interval sign, the sphere and a mixture branch
REWRITTEN = ["literature/kumaraswamy", "literature/triangular", "literature/weibull", "literature/tent",
             "literature/annulus", "literature/normal_erfinv", "concentric_disk", "uniform_spherical_cap"]


@pytest.mark.parametrize("stem", REWRITTEN)
def test_rewriting_a_certificate_from_its_replay_keeps_every_record(tmp_path: Path, stem: str) -> None:
    """``--write-proofs`` re-records a replayed check from the replay's result: every record
    comes back byte for byte (kumaraswamy's once lost its linear_cuts flag and then no longer
    replayed).  --timeout 0: no search, only the replays."""
    from isval_sym.prove import prove_path
    src = ROOT / "specs" / f"{stem}.yaml"
    proof = src.parent / ".proofs" / f"{src.stem}.json"
    (tmp_path / ".proofs").mkdir()
    shutil.copy(src, tmp_path / src.name)
    shutil.copy(proof, tmp_path / ".proofs" / proof.name)
    before = json.loads(proof.read_text())
    assert before["checks"], stem
    rep = prove_path(str(tmp_path / src.name), ProveOptions(timeout=0.0, proofs="write"))
    replayed = {c.check: c.evidence.get("certificate") for c in rep.checks if c.check in before["checks"]}
    assert set(replayed.values()) == {certificate.REPLAYED}, replayed
    after = json.loads((tmp_path / ".proofs" / proof.name).read_text())
    assert after["key"] == before["key"]
    assert {k: after["checks"].get(k) for k in before["checks"]} == before["checks"]
