"""What the random-scene benchmark records per plan: Coal distance queries (a counting pass) and the heuristic
layers of the local method a plan goes through (issue 13 item 5: what each layer buys)."""

from __future__ import annotations

import time

__all__ = ["LAYERS", "LayerRecorder", "QueryCounter", "layer_recorder", "layer_table"]


class QueryCounter:
    """Counts Coal distance queries (one ``pin.computeDistances`` call: one configuration × one obstacle) while
    active, by wrapping the Pinocchio module function (the counted pass is separate from the timed one)."""

    def __init__(self) -> None:
        self.count = 0
        self._original = None

    def __enter__(self) -> QueryCounter:
        import pinocchio as pin

        self._original = original = pin.computeDistances

        def counted(*args):
            self.count += 1
            return original(*args)

        pin.computeDistances = counted
        return self

    def __exit__(self, *exc) -> None:
        import pinocchio as pin

        pin.computeDistances = self._original


class LayerRecorder:
    """A :class:`cfpath.planning.Strategy` (cfpath's defaults) that records the layers a plan goes through, with the
    time and the distance queries (of ``counter``, if given) at each."""

    def __init__(self, counter: QueryCounter | None = None) -> None:
        from cfpath.planning import Strategy

        self.events: list[tuple[str, float, int]] = []
        self.counter = counter
        self.strategy = Strategy(observe=self._note)

    def _note(self, event: str) -> None:
        self.events.append((event, time.perf_counter(), self.counter.count if self.counter is not None else 0))

    def clear(self) -> None:
        self.events.clear()

    def summary(self) -> list[str]:
        """The layers of the last plan: ``"layout k"`` (k-th distinct layout, 0 = the encounters' windows) that
        gave the plan, ``"rescue pass"`` if the second pass did, ``"rescue"`` if a window was rescued by sampling,
        ``"re-optimise"`` if a certificate dip was re-optimised (the last two in that layout), ``"failed"`` if no
        layout gave a plan."""
        ev = [e for e, _, _ in self.events]
        if "solved" not in ev:
            return ["failed"]
        k = max(i for i, e in enumerate(ev) if e.startswith("layout "))
        out = [ev[k]] + (["rescue pass"] if "rescue pass" in ev else [])
        return out + [extra for extra in ("rescue", "re-optimise") if extra in ev[k:]]

    def costs(self, t_end: float, q_end: int) -> dict[str, tuple[float, int]]:
        """Per layer of the last plan, the time [ms] and the distance queries spent in it: a layout from its event
        to the next one (its windows' SQP and its first certificate), ``"re-optimise"`` its rounds, ``"rescue
        pass"`` the whole second pass (``t_end``, ``q_end``: the plan's end; the scan before the first layout is in
        none)."""
        out: dict[str, tuple[float, int]] = {}
        marks = [e for e in self.events if e[0] != "rescue"]
        second = False
        for (event, t, q), (_, t_next, q_next) in zip(marks, [*marks[1:], ("end", t_end, q_end)]):
            second = second or event == "rescue pass"
            if event == "solved":
                continue
            label = "rescue pass" if second else event
            ms, n = out.get(label, (0.0, 0))
            out[label] = (ms + 1e3 * (t_next - t), n + q_next - q)
        return out


def layer_recorder(counter: QueryCounter | None = None) -> LayerRecorder | None:
    """A recorder of the heuristic layers, if this cfpath has injectable strategies (cfpath.planning)."""
    try:
        return LayerRecorder(counter)
    except ImportError:
        return None


#: the heuristic layers of the local method, in the order a plan reaches them
LAYERS = ("layout 0", "re-optimise", "layout 1", "layout 2", "rescue pass")


def layer_table(rows: list[dict]) -> list[dict]:
    """What each heuristic layer buys (issue 13 item 5): per layer, the scenes it solved that the earlier layers did
    not (``layout 0``: solved by the encounters' windows and their first certificate; ``re-optimise``: solved after
    a re-optimisation round of the layout that gave the plan; ``layout 1``/``2``: by the merged / whole-trajectory
    window in the first pass; ``rescue pass``: by the second pass with sampling rescue), the scenes that reached it,
    and the time [ms] and distance queries spent in it over all scenes (from the untimed counting pass)."""
    out = []
    for layer in LAYERS:
        solved = 0
        for r in rows:
            used = r.get("layers", [])
            if "failed" in used or not used:
                continue
            if layer == "rescue pass":
                solved += "rescue pass" in used
            elif layer == "re-optimise":
                solved += "re-optimise" in used and "rescue pass" not in used
            else:
                solved += used[0] == layer and "re-optimise" not in used and "rescue pass" not in used
        costs = [r["layer_costs"][layer] for r in rows if layer in r.get("layer_costs", {})]
        out.append({"layer": layer, "solved": solved, "reached": len(costs),
                    "ms": float(sum(c[0] for c in costs)), "queries": int(sum(c[1] for c in costs))})
    return out
