"""Three small stages that count their calls, to test caching and resume in the runner."""

from lfd.stage import StageResult

CALLS: list[str] = []


def make(ctx, inputs):
    CALLS.append("demos")
    return StageResult({"x": {"v": ctx.rng("demos").normal(size=4) * ctx.cfg.demos["scale"]}}, {"n": 4})


def double(ctx, inputs):
    CALLS.append("filter")
    return StageResult({"y": {"v": 2 * inputs["demos"]["x"]["v"]}}, {"sum": float(inputs["demos"]["x"]["v"].sum())})


def fail_once(ctx, inputs):
    CALLS.append("regressor")
    if ctx.cfg.regressor.get("crash"):
        raise KeyboardInterrupt("killed mid-stage")
    return StageResult(
        {"z": {"v": inputs["filter"]["y"]["v"] + 1}}, {"max": float((inputs["filter"]["y"]["v"] + 1).max())}
    )


def report_inputs(ctx, inputs):
    """A stage that only says which upstream artefacts it was handed (``uses``: none required)."""
    CALLS.append("report")
    return StageResult({}, {"inputs": sorted(inputs)})
