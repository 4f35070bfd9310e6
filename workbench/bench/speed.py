"""``python -m workbench bench``: speed on this machine, as ratios against baselines run in the same process.

Shared machines are noisy, so every absolute time comes with a baseline
measured moments before in the same process (python-control's
``forced_response`` on the same system, numpy's ``lstsq`` on the same
regression). Each timing is the best of a few repeats.
"""

from __future__ import annotations

import resource
import time

import numpy as np

from workbench.experiments import excitation
from workbench.simulation import run as simulation
from workbench.ship.vessels import CARGO
from workbench.bench.cases import observer_cases, read_log_cases, simulation_cases


def _best(fn, repeats: int = 3):
    best, out = float("inf"), None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


def bench_simulation() -> dict:
    """300 000-step cargo closed loop: exact FOH simulation vs ``control.forced_response``."""
    cases = simulation_cases(CARGO, duration_s=6000.0, dt=0.02)
    t_ref, ref = _best(cases["forced_response"], repeats=1)
    t_ours, psi = _best(cases["exact"])
    return {"steps": len(psi), "ours_s": t_ours, "forced_response_s": t_ref, "speedup": t_ref / t_ours,
            "max_abs_diff_rad": float(np.max(np.abs(psi - ref)))}


def bench_rwlssvr() -> dict:
    """RW-LSSVR fit on 180 000 × 4 cargo regressors (the article's training set) vs a plain lstsq."""
    from workbench.identification.regression.lssvr import RWLSSVR
    from workbench.identification.regression.form import regressors

    t = np.arange(300_000) * 0.02
    traj = simulation.simulate_exact(CARGO, t, excitation.article_sinusoid(CARGO).setpoint(t))
    n = 180_000
    rng = np.random.default_rng(0)
    x = regressors(traj.r_dot[:n], traj.r[:n], traj.delta_dot[:n], traj.delta[:n])
    # equation noise of 5 % of the target makes the reweighting iterate (7–11 passes), as real data do
    y = traj.r_ddot[:n] + 0.05 * np.std(traj.r_ddot[:n]) * rng.standard_normal(n)
    xa = np.column_stack([x, np.ones(n)])
    t_lstsq, _ = _best(lambda: np.linalg.lstsq(xa, y, rcond=None))
    t_fit, model = _best(lambda: RWLSSVR(C=1e6).fit(x, y))
    return {"samples": n, "fit_s": t_fit, "lstsq_s": t_lstsq, "ratio_to_lstsq": t_fit / t_lstsq,
            "iterations": int(getattr(model, "n_iter_", -1))}


def bench_identify() -> dict:
    """Default identifier on 150 000 noisy samples (patrol, multisine), including uncertainty."""
    from workbench.identification import DEFAULT_METHOD, IdentifyOptions, identify
    from workbench.ship.vessels import PATROL

    exc = excitation.from_name("multisine", PATROL, seed=1)
    sensor = simulation.SensorModel(heading_sigma_deg=0.1, rudder_sigma_deg=0.1, seed=1)
    _, log = simulation.run(PATROL, exc, 150_000 * 0.02, dt=0.02, sensor=sensor)
    t_id, res = _best(lambda: identify(log, DEFAULT_METHOD, IdentifyOptions(T_m=PATROL.T_m)), repeats=1)
    return {"samples": len(log), "method": DEFAULT_METHOD, "identify_s": t_id,
            "has_ci95": bool(res.ci95)}


def bench_identify_structures() -> dict:
    """Default ``auto`` (all structures and the selection) on 5 min of a 20 Hz nonlinear 20/20 zigzag."""
    from workbench.identification import identify
    from workbench.studies.synthetic import NonlinearShip, zigzag_log

    log, _ = zigzag_log(NonlinearShip(), 20.0, duration_s=300.0, dt=0.05, seed=1)
    t_id, res = _best(lambda: identify(log, "auto"))
    return {"samples": len(log), "identify_s": t_id, "selected": res.structure}


def bench_observers() -> dict:
    """Each observer and filter over one 300 000-sample noisy cargo log, s (best of 3)."""
    return {name: _best(case)[0] for name, case in observer_cases().items()}


def bench_streaming(simulated_s: float = 200.0, repeats: int = 7) -> dict:
    """The live app's stream (cargo, Δt = 0.02 s, 25 chunks per wall second) against the plain
    linear P stream, in ms per simulated second, for the chunk sizes of time warps 1×, 10× and
    100× (2, 20 and 200 samples per chunk): every option on (rudder limits, PID, cubic
    manoeuvring term, disturbance, gusts, waves, position), and the P loop with gear limits
    and the same environment (the limits seldom bind, so most chunks run vectorised). Each
    run starts a new stream, so the set-up is in the cost."""
    from workbench.ship import autopilot
    from workbench.ship.environment import Environment
    from workbench.ship.fleet import vessel_named
    from workbench.simulation.streaming import StepSimulator

    exc = excitation.default_excitation(CARGO)
    environment = Environment(offset_deg=2.0, variation_deg=1.0, gust_deg=1.0, wave_std_deg=0.5, seed=1)
    everything = dict(limits=vessel_named("cargo").gear, autopilot=autopilot.suggested(CARGO, "pid"),
                      environment=environment)
    out = {}
    for warp in (1, 10, 100):
        n = 2 * warp
        calls = max(1, int(simulated_s / (n * 0.02)))
        noise = np.zeros(n)
        p_limited = dict(limits=everything["limits"], environment=environment)
        cases = (("plain", CARGO, {}), ("every_option", CARGO.with_(n1=0.8, n3=100.0), everything),
                 ("p_limits_environment", CARGO, p_limited))
        best = {name: float("inf") for name, _, _ in cases}
        # The cases take turns, round after round, so a burst of load on the shared machine
        # slows all of them alike; each keeps its best round.
        for _ in range(repeats):
            for name, params, options in cases:
                def stream(params=params, options=options):
                    sim = StepSimulator(params, 0.02, excitation=exc, **options)
                    for _ in range(calls):
                        sim.step(n, psi_noise=noise)
                best[name] = min(best[name], _best(stream, repeats=1)[0])
        costs = {name: value / (calls * n * 0.02) * 1e3 for name, value in best.items()}
        out[f"warp_{warp}"] = {"samples_per_chunk": n, "plain_ms_per_sim_s": costs["plain"],
                               "every_option_ms_per_sim_s": costs["every_option"],
                               "ratio": costs["every_option"] / costs["plain"],
                               "p_limits_environment_ms_per_sim_s": costs["p_limits_environment"],
                               "p_limits_environment_ratio": costs["p_limits_environment"] / costs["plain"]}
    return out


def bench_reproduce_cargo() -> dict:
    """The whole cargo pipeline of ``reproduce`` (simulate, ESO, EKF, every method, validation)."""
    from workbench.studies.reproduce import run_vessel

    t_all, result = _best(lambda: run_vessel("cargo"), repeats=1)
    t_article, _ = _best(lambda: run_vessel("cargo", method_names=["rw-lssvr"]), repeats=1)
    return {"all_methods_s": t_all, "article_method_only_s": t_article}


def bench_read_log() -> dict:
    """Reading a 2 h 50 Hz log (360 000 rows, from memory): read_log_csv vs a bare np.loadtxt."""
    exc = excitation.from_name("multisine", CARGO, seed=1)
    sensor = simulation.SensorModel(heading_sigma_deg=0.1, rudder_sigma_deg=0.1, seed=1)
    _, log = simulation.run(CARGO, exc, 7200.0, dt=0.02, sensor=sensor)
    cases = read_log_cases(log)
    t_read, read = _best(cases["read_log_csv"])
    t_loadtxt, _ = _best(cases["np.loadtxt"])
    return {"rows": len(read), "megabytes": cases["bytes"] / 2**20, "read_log_csv_s": t_read,
            "loadtxt_s": t_loadtxt, "ratio_to_loadtxt": t_read / t_loadtxt}


#: What the long-log identifications are held to on a quiet machine.
LONG_TARGETS = {"2h_auto": "target < 1 s", "2h_output-error": "the page's method; Identify → overlay < 1.5 s",
                "20min_auto": "target < 2 s"}


def bench_identify_long() -> dict:
    """Identify a 2 h 50 Hz log read from its CSV (cargo, multisine, σψ = σδ = 0.1°) with the default
    method and with the page's output-error, and ``auto`` on its first 20 min, each as a ratio to
    reading that CSV (from memory) in the same process; best of 3."""
    from workbench.identification import DEFAULT_METHOD, identify

    exc = excitation.from_name("multisine", CARGO, seed=1)
    sensor = simulation.SensorModel(heading_sigma_deg=0.1, rudder_sigma_deg=0.1, seed=1)
    _, log = simulation.run(CARGO, exc, 7200.0, dt=0.02, sensor=sensor)
    out = {}
    for key, part in (("2h", log), ("20min", log.slice(0, 60_000))):
        data = read_log_cases(part)["read_log_csv"]
        t_read, read = _best(data)
        methods = (DEFAULT_METHOD, "output-error") if key == "2h" else ("auto",)
        for method in methods:
            t_id, res = _best(lambda: identify(read, method))
            out[f"{key}_{method}"] = {"samples": len(read), "read_s": t_read, "identify_s": t_id,
                                     "ratio_to_read": t_id / t_read, "structure": res.structure}
    return out


def bench_hull_stream(repeats: int = 5) -> dict:
    """One wall second of the live stream at warp 50 (``step(2500)`` at Δt = 0.02 s) with the 3-DOF
    Mariner as the ship, against the Nomoto stream of the same preset, gear and PID autopilot (the
    cases take turns; each keeps its best round)."""
    from workbench.ship import autopilot
    from workbench.ship.fleet import vessel_named
    from workbench.simulation.hull_stream import HullSimulator
    from workbench.simulation.streaming import StepSimulator

    ship = vessel_named("mariner")
    options = dict(limits=ship.gear, autopilot=autopilot.suggested(ship.params, "pid"), allow_unstable=True)
    sims = {name: kind(ship.params, 0.02, **options) for name, kind in (("hull", HullSimulator),
                                                                       ("nomoto", StepSimulator))}
    best = {name: float("inf") for name in sims}
    for _ in range(repeats):
        for name, sim in sims.items():
            best[name] = min(best[name], _best(lambda: sim.step(2500, psi_set=0.5), repeats=1)[0])
    return {"hull_s": best["hull"], "nomoto_s": best["nomoto"], "ratio": best["hull"] / best["nomoto"]}


def bench_kvlcc2_tab(repeats: int = 5) -> dict:
    """One wall second of a whole tab at warp 50 (``LiveLoop.advance(2500)``: simulate, measure, observe,
    record) with the KVLCC2's 3-DOF MMG hull as the true ship, against the same tab on its Nomoto model
    (a 10/10 zigzag, the preset's gear; the cases take turns, each keeps its best round)."""
    from dataclasses import replace

    from workbench.app.state.live import LiveLoop
    from workbench.app.state.settings import TRUE_SHIPS, Settings
    from workbench.ship.fleet import vessel_named

    ship = vessel_named("kvlcc2")
    base = replace(Settings.for_vessel(ship, 300.0), excitation="zigzag", amplitude_deg=10.0)
    loops = {name: LiveLoop(ship.params, ship, replace(base, true_ship=true_ship), record_samples=100_000)
             for name, true_ship in (("hull", TRUE_SHIPS[1]), ("nomoto", TRUE_SHIPS[0]))}
    best = {name: float("inf") for name in loops}
    try:
        for _ in range(repeats):
            for name, loop in loops.items():
                best[name] = min(best[name], _best(lambda: loop.advance(2500), repeats=1)[0])
    finally:
        for loop in loops.values():
            loop.release()
    return {"hull_s": best["hull"], "nomoto_s": best["nomoto"], "ratio": best["hull"] / best["nomoto"]}


def _child_cpu(argv: list[str], repeats: int = 5) -> float:
    """Least user + system CPU seconds of ``argv`` as a child process, over ``repeats`` runs."""
    import subprocess
    import sys

    best = float("inf")
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([sys.executable, *argv], capture_output=True, check=False)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        best = min(best, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime))
    return best


def bench_startup() -> dict:
    """CPU of ``identify`` refusing a two-line bad CSV, against a bare ``python -c pass``."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as folder:
        bad = Path(folder) / "bad.csv"
        bad.write_text("time_s,heading_deg\n0,1\n")
        refuse = _child_cpu(["-m", "workbench", "identify", str(bad)])
    bare = _child_cpu(["-c", "pass"])
    return {"identify_bad_csv_cpu_s": refuse, "python_pass_cpu_s": bare,
            "ratio": refuse / max(bare, 1e-3)}


def run() -> dict:
    startup = bench_startup()
    read = bench_read_log()
    long_identify = bench_identify_long()
    sim = bench_simulation()
    fit = bench_rwlssvr()
    rep = bench_reproduce_cargo()
    ident = bench_identify()
    structures = bench_identify_structures()
    observers = bench_observers()
    streaming = bench_streaming()
    hull_stream = bench_hull_stream()
    kvlcc2_tab = bench_kvlcc2_tab()
    return {
        "simulate_vs_forced_response": sim,
        "rwlssvr_fit_180k_s": fit["fit_s"],
        "rwlssvr_fit": fit,
        "reproduce_cargo_s": rep["article_method_only_s"],
        "reproduce_cargo": rep,
        "identify_150k": ident,
        "identify_structures_6k": structures,
        "observers_300k_s": observers,
        "read_log_2h": read,
        "identify_long": long_identify,
        "streaming": streaming,
        "hull_stream": hull_stream,
        "kvlcc2_tab": kvlcc2_tab,
        "startup": startup,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def format_report(result: dict) -> str:
    if "simulate_vs_forced_response" not in result:  # the browser benchmark's dict
        return "\n".join(f"{k}: {v}" for k, v in result.items())
    sim, fit, rep, ident = (result["simulate_vs_forced_response"], result["rwlssvr_fit"],
                            result["reproduce_cargo"], result["identify_150k"])
    return "\n".join([
        f"simulation, {sim['steps']} steps: {sim['ours_s'] * 1e3:.1f} ms vs forced_response "
        f"{sim['forced_response_s'] * 1e3:.0f} ms  → {sim['speedup']:.0f}× faster, max |Δψ| {sim['max_abs_diff_rad']:.2e} rad"
        "   (target ≥ 20×, < 1e-9 rad)",
        f"RW-LSSVR fit, {fit['samples']} × 4: {fit['fit_s'] * 1e3:.1f} ms ({fit['ratio_to_lstsq']:.2f}× one lstsq, "
        f"{fit['iterations']} reweighting passes)   (target < 50 ms)",
        f"reproduce cargo, article pipeline: {rep['article_method_only_s']:.2f} s; with every method "
        f"{rep['all_methods_s']:.2f} s   (target < 3 s)",
        f"identify ({ident['method']}), {ident['samples']} samples with uncertainty: {ident['identify_s']:.2f} s"
        "   (target < 5 s)",
        f"identify auto (all structures + selection), {result['identify_structures_6k']['samples']} samples "
        f"(5 min at 20 Hz): {result['identify_structures_6k']['identify_s']:.2f} s, selected "
        f"{result['identify_structures_6k']['selected']}   (target < 1 s)",
        "observers, 300000 samples: " + ", ".join(f"{k} {v * 1e3:.0f} ms"
                                                   for k, v in result["observers_300k_s"].items()),
        f"read a 2 h 50 Hz log ({result['read_log_2h']['rows']} rows, {result['read_log_2h']['megabytes']:.0f} MB): "
        f"{result['read_log_2h']['read_log_csv_s']:.2f} s ({result['read_log_2h']['ratio_to_loadtxt']:.1f}× a bare "
        "np.loadtxt of it)",
        *(f"identify {key.replace('_', ' ')} ({v['samples']} samples at 50 Hz, read from CSV): {v['identify_s']:.2f} s = "
          f"{v['ratio_to_read']:.1f}× reading the file ({v['read_s']:.2f} s), chose {v['structure']}"
          f"   ({LONG_TARGETS.get(key, '')})"
          for key, v in result.get("identify_long", {}).items()),
        "live stream, every option on vs plain linear, per simulated second: " + ", ".join(
            f"warp {key[5:]}× {v['every_option_ms_per_sim_s']:.2f} vs {v['plain_ms_per_sim_s']:.2f} ms "
            f"({v['ratio']:.2f}×; P with limits and environment {v['p_limits_environment_ratio']:.2f}×)"
            for key, v in result.get("streaming", {}).items()) + "   (target ≤ 2×)",
        f"live 3-DOF hull, step(2500) = 1 s at warp 50: {result['hull_stream']['hull_s'] * 1e3:.0f} ms vs the "
        f"Nomoto stream {result['hull_stream']['nomoto_s'] * 1e3:.0f} ms ({result['hull_stream']['ratio']:.1f}×)"
        "   (target < 500 ms)",
        f"KVLCC2 tab, LiveLoop.advance(2500) = 1 s at warp 50: 3-DOF MMG hull {result['kvlcc2_tab']['hull_s'] * 1e3:.0f} ms "
        f"vs its Nomoto model {result['kvlcc2_tab']['nomoto_s'] * 1e3:.0f} ms ({result['kvlcc2_tab']['ratio']:.1f}×)"
        "   (target < 500 ms)",
        f"identify refusing a bad 2-line CSV: {result['startup']['identify_bad_csv_cpu_s']:.2f} s of CPU, "
        f"{result['startup']['ratio']:.0f}× a bare python -c pass   (target < 0.5 s)",
        f"peak RSS {result['peak_rss_mb']:.0f} MB   (target < 500 MB)",
    ])
