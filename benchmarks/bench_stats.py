"""Statistics benchmarks: GMM fit and GMR prediction, ours beside the `gmr` package (2.0.3).

    .venv/bin/python -m benchmarks.run -k stats
    .venv/bin/python benchmarks/bench_stats.py        # prints the entries

Data: 4 synthetic trials x 2500 samples of xi = [t, p, r, d] (lfd.testing.stats, the gripper
pointing down), the same arrays for both sides. Targets: fit K = 16 >= 10x faster than the peer;
mean + covariance at 2500 query times in < 20 ms. TP-GMM (trials whose box start moves,
lfd.testing.frames): fit <= 3 s, a reference for new frames <= 20 ms.
"""

from __future__ import annotations

import time

import numpy as np


def _xi():
    from lfd.stats.dataset import build_demos
    from lfd.testing.stats import synthetic_trajectories

    demos = build_demos(synthetic_trajectories(4, 2500, rng=0))
    return demos.xi, demos.query_times(100.0)[:2500]


def _best(f, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def _median_interleaved(fs: dict, repeat: int) -> dict:
    """Median seconds of each callable, calls interleaved (a b a b ...) so both see the same load."""
    ts = {k: [] for k in fs}
    for _ in range(repeat):
        for k, f in fs.items():
            t0 = time.perf_counter()
            f()
            ts[k].append(time.perf_counter() - t0)
    return {k: float(np.median(v)) for k, v in ts.items()}


def bench_gmm_fit() -> list[dict]:
    """K = 16 on 4 x 2500 samples: ours (EM on standardised data, time-binned init, tol 1e-3; the
    vectorised NumPy EM and scikit-learn's) vs gmr.GMM.from_samples (its own EM, k-means++ init,
    100 iterations max, same standardised data). Medians of interleaved repeats."""
    import gmr

    from lfd.stats.gmr import GaussianMixtureRegression, Standardiser

    xi, _ = _xi()
    ours = GaussianMixtureRegression(16, init="time", tol=1e-3, coarse=1)
    sk = GaussianMixtureRegression(16, init="time", tol=1e-3, em="sklearn", coarse=1)
    km = GaussianMixtureRegression(16, init="kmeans", tol=1e-3, coarse=1)
    coarse = GaussianMixtureRegression(16, init="time", tol=1e-3, coarse=4)
    Z = Standardiser.fit(xi)(xi)
    peer = gmr.GMM(16, random_state=0)

    def peer_fit():  # a new GMM each time: from_samples on a fitted one continues from its parameters
        nonlocal peer
        peer = gmr.GMM(16, random_state=0)
        peer.from_samples(Z, init_params="kmeans++", n_iter=100)

    t = _median_interleaved(
        {
            "ours": lambda: ours.fit(xi[:, 0], xi[:, 1:]),
            "sklearn": lambda: sk.fit(xi[:, 0], xi[:, 1:]),
            "kmeans": lambda: km.fit(xi[:, 0], xi[:, 1:]),
            "coarse": lambda: coarse.fit(xi[:, 0], xi[:, 1:]),
            "peer": peer_fit,
        },
        5,
    )
    ll_ours, ll_sk = ours.score(), sk.score()
    ll_peer = float(np.mean(np.log(np.maximum(peer.to_probability_density(Z), 1e-300))))
    dmu = float(np.abs(ours.mixture_z_.means - sk.mixture_z_.means).max())
    n = f"{len(xi)} samples x 8 features"
    peer_name = "gmr 2.0.3 GMM.from_samples"
    return [
        {
            "name": "gmm_fit_K16_4x2500",
            "ours": t["ours"],
            "peer": t["peer"],
            "peer_name": peer_name,
            "unit": "s",
            "higher_is_better": False,
            "notes": f"{n}; ours NumPy EM init=time, {ours.info_.n_iter} iter, mean log-lik {ll_ours:.6f} "
            f"(peer {ll_peer:.3f}, standardised units); target >= 10x; medians of 5 interleaved",
        },
        {
            "name": "gmm_fit_K16_4x2500_sklearn",
            "ours": t["sklearn"],
            "peer": t["peer"],
            "peer_name": peer_name,
            "unit": "s",
            "higher_is_better": False,
            "notes": f"{n}; ours scikit-learn EM init=time (regressor.em=sklearn), {sk.info_.n_iter} iter, "
            f"log-lik {ll_sk:.6f} (NumPy EM - sklearn: {ll_ours - ll_sk:+.1e}; max |d mean| {dmu:.1e})",
        },
        {
            "name": "gmm_fit_K16_4x2500_kmeans",
            "ours": t["kmeans"],
            "peer": t["peer"],
            "peer_name": peer_name,
            "unit": "s",
            "higher_is_better": False,
            "notes": f"{n}; ours NumPy EM init=kmeans, {km.info_.n_iter} iter",
        },
        {
            "name": "gmm_fit_K16_4x2500_coarse4",
            "ours": t["coarse"],
            "peer": t["peer"],
            "peer_name": peer_name,
            "unit": "s",
            "higher_is_better": False,
            "notes": f"{n}; ours NumPy EM init=time, coarse=4: {coarse.info_.coarse_iter} iter on every 4th sample, "
            f"then {coarse.info_.n_iter} on all; log-lik {coarse.score():.6f}",
        },
    ]


def bench_gmm_select() -> list[dict]:
    """The regressor's default fit: EM starts {time, k-means++/s} chosen by leave-one-trial-out held-out
    likelihood (2 candidates x 4 folds) and the refit, against one time-binned fit (both coarse=4)."""
    import lfd.stats.regressors  # noqa: F401  (registers gmr)
    from lfd import registry
    from lfd.stats.dataset import build_demos
    from lfd.testing.stats import synthetic_trajectories

    demos = build_demos(synthetic_trajectories(4, 2500, rng=0))
    sel = registry.build("regressor", {"name": "gmr"})
    one = registry.build("regressor", {"name": "gmr", "select": False})
    t = _median_interleaved({"sel": lambda: sel.fit(demos, seed=0), "one": lambda: one.fit(demos, seed=0)}, 3)
    rep = sel.fit_report()
    return [
        {
            "name": "gmm_fit_K16_4x2500_select",
            "ours": t["sel"],
            "peer": t["one"],
            "peer_name": "ours, one time-binned fit (select=false)",
            "unit": "s",
            "higher_is_better": False,
            "notes": f"chosen {rep['selection']['chosen']}; held-out log-lik per sample "
            f"{rep['selection']['candidates']}; medians of 3",
        }
    ]


def bench_gmr_predict() -> list[dict]:
    """Mean + total covariance at 2500 query times (K = 16, 7 outputs given t), on one mixture."""
    import gmr

    from lfd.stats.gmr import GaussianMixtureRegression
    from lfd.stats.mixture import Conditioner

    xi, tq = _xi()
    g = GaussianMixtureRegression(16, init="time", coarse=1, tol=1e-4).fit(xi[:, 0], xi[:, 1:])
    t_ours = _best(lambda: g.predict(tq), 20)
    mix = g.mixture
    t_cold = _best(lambda: Conditioner(mix, [0])(tq[:, None]), 20)  # incl. the per-mixture factorisations
    peer = gmr.GMM(16, priors=mix.weights, means=mix.means, covariances=mix.covariances)

    def peer_full():
        return [peer.condition([0], tq[i : i + 1]).to_mvn() for i in range(len(tq))]

    t_peer = _best(peer_full, 1)
    t_peer_mean = _best(lambda: peer.predict([0], tq[:, None]), 5)
    mean, cov = g.predict(tq)
    mv = peer_full()
    err_m = max(np.abs(m.mean - mean[i]).max() for i, m in enumerate(mv))
    err_c = max(np.abs(m.covariance - cov[i]).max() for i, m in enumerate(mv))
    return [
        {
            "name": "gmr_mean_cov_2500",
            "ours": t_ours * 1e3,
            "peer": t_peer * 1e3,
            "peer_name": "gmr 2.0.3 condition().to_mvn() per sample",
            "unit": "ms",
            "higher_is_better": False,
            "notes": f"K=16, 7 outputs; max |diff| mean {err_m:.1e}, cov {err_c:.1e} (xi units); target < 20 ms; "
            f"ours best of 20 (cached factorisation; {t_cold * 1e3:.1f} ms including it)",
        },
        {
            "name": "gmr_mean_only_2500",
            "ours": _best(lambda: g.predict(tq, return_cov=False), 20) * 1e3,
            "peer": t_peer_mean * 1e3,
            "peer_name": "gmr 2.0.3 GMM.predict (mean only)",
            "unit": "ms",
            "higher_is_better": False,
            "notes": "conditional mean only, best of 20 / 5",
        },
    ]


def _tpgmm_fitted():
    import lfd.stats.tpgmm  # noqa: F401  (registers tpgmm)
    from lfd import registry
    from lfd.stats.dataset import build_demos
    from lfd.stats.tpgmm import nominal_frames
    from lfd.testing.frames import framed_trajectories
    from lfd.world.task import TaskConfig

    trajs, frames = framed_trajectories(4, 2500, rng=0)
    demos = build_demos(trajs)
    reg = registry.build("regressor", {"name": "tpgmm", "figures": False})
    reg.task_frames, reg.query_frames = frames, nominal_frames(TaskConfig())
    return reg, demos


def bench_tpgmm_fit() -> list[dict]:
    """TP-GMM, K = 32 (the default) over {B0} and {R} (16 features, block-diagonal EM, coarse=4) on
    4 x 2500 samples of trials whose box start moves (lfd.testing.frames), beside one GMR fit of the
    same trials (K = 32, time-binned, coarse=4, select=false). Target: <= 3 s."""
    from lfd import registry

    reg, demos = _tpgmm_fitted()
    gmr = registry.build("regressor", {"name": "gmr", "select": False})
    t = _median_interleaved({"ours": lambda: reg.fit(demos, seed=0), "gmr": lambda: gmr.fit(demos, seed=0)}, 3)
    rep = reg.fit_report()
    return [
        {
            "name": "tpgmm_fit_K32_2frames_4x2500",
            "ours": t["ours"],
            "peer": t["gmr"],
            "peer_name": "ours, gmr on the same trials (select=false)",
            "unit": "s",
            "higher_is_better": False,
            "notes": f"{rep['n_iter']} EM iterations after {rep['coarse_iter']} on every 4th sample; target <= 3 s; "
            "medians of 3 interleaved",
        }
    ]


def bench_tpgmm_regenerate() -> list[dict]:
    """A reference for new frames ({B0} moved 30 mm / 20 deg) at 2500 query times: the frames' GMR given t
    is kept per query grid, so new frames cost moving each frame's Gaussians and their product on SO(3);
    beside the same call with the GMR redone (a new query grid). Target: <= 20 ms."""
    import time as _time

    from lfd.testing.frames import BOX_NOMINAL, box_frame

    reg, demos = _tpgmm_fitted()
    reg.fit(demos, seed=0)
    t = demos.query_times(100.0)[:2500]
    rng = np.random.default_rng(0)
    news = [
        {
            "B0": box_frame(
                BOX_NOMINAL[0] + 0.03 * rng.uniform(-1, 1),
                BOX_NOMINAL[1] + 0.03 * rng.uniform(-1, 1),
                np.radians(20.0) * rng.uniform(-1, 1),
            ),
            "R": np.eye(4),
        }
        for _ in range(20)
    ]
    reg.reference_for(news[0], t)  # the grid's GMR, once
    it = iter(news * 2)
    cpu0 = _time.process_time()
    warm = _best(lambda: reg.reference_for(next(it), t), 20)
    cpu = (_time.process_time() - cpu0) / 20

    def cold():
        reg._local = None
        reg.reference_for(news[1], t)

    t_cold = _best(cold, 5)
    return [
        {
            "name": "tpgmm_regenerate_2500",
            "ours": warm * 1e3,
            "peer": t_cold * 1e3,
            "peer_name": "ours, with the frames' GMR redone",
            "unit": "ms",
            "higher_is_better": False,
            "notes": "2 frames, 7 outputs; best of 20 new frames (mean "
            f"CPU {cpu * 1e3:.1f} ms a call); target <= 20 ms",
        }
    ]


if __name__ == "__main__":
    import json

    for f in (bench_gmm_fit, bench_gmm_select, bench_gmr_predict, bench_tpgmm_fit, bench_tpgmm_regenerate):
        for e in f():
            print(json.dumps(e))
