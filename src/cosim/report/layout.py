"""A small layered graph layout (left to right), pure Python, deterministic: what :mod:`cosim.report.diagram` uses.

Steps of the usual layered (Sugiyama) scheme, kept simple for systems of a few dozen boxes: cycles broken by
reversing the back edges of a depth-first search in declaration order; layers by longest path; order within
a layer by repeated barycenter sweeps; vertical positions pulled toward the neighbours' centres, overlaps
pushed apart (gap :data:`GAP_Y`); layers :data:`GAP_X` apart.
"""

from __future__ import annotations

from dataclasses import dataclass

GAP_X = 120.0  # px between layers (room for edge labels)
GAP_Y = 28.0  # px between boxes of one layer
MARGIN = 16.0


@dataclass
class Placed:
    """A box's top-left corner and size (px, y down)."""

    x: float
    y: float
    w: float
    h: float

    @property
    def cy(self) -> float:
        return self.y + self.h / 2


def _acyclic(names: list[str], links: list[tuple[str, str]]) -> list[tuple[str, str]]:
    """``links`` with the back edges of a DFS (in the order of ``names``) reversed, self-links dropped."""
    succ: dict[str, list[str]] = {n: [] for n in names}
    for a, b in links:
        if a != b and b not in succ[a]:
            succ[a].append(b)
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    out: list[tuple[str, str]] = []
    for root in names:
        if root in state:
            continue
        stack = [(root, iter(succ[root]))]
        state[root] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[node] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                out.append((nxt, node))
            else:
                out.append((node, nxt))
                if nxt not in state:
                    state[nxt] = 1
                    stack.append((nxt, iter(succ[nxt])))
    return list(dict.fromkeys(out))


def _layers(names: list[str], dag: list[tuple[str, str]]) -> dict[str, int]:
    """Longest-path layer of each name (sources at 0)."""
    preds: dict[str, list[str]] = {n: [] for n in names}
    for a, b in dag:
        preds[b].append(a)
    layer: dict[str, int] = {}

    def of(n: str, seen: tuple = ()) -> int:
        if n not in layer:
            layer[n] = max((of(p, (*seen, n)) + 1 for p in preds[n] if p not in seen), default=0)
        return layer[n]

    for n in names:
        of(n)
    return layer


def layer_layout(names: list[str], sizes: dict[str, tuple[float, float]], links: list[tuple[str, str]],
                 ties: list[tuple[str, str]] = ()) -> tuple[dict[str, Placed], float, float]:
    """Place boxes ``names`` of ``sizes`` (w, h px) so ``links`` (a, b) run left to right where they can;
    ``ties`` (a, b) only pull a and b together (order and height, not layer). Returns the positions and
    the width and height of the drawing (margins included)."""
    dag = _acyclic(names, links)
    layer = _layers(names, dag)
    count = max(layer.values(), default=-1) + 1
    rows: list[list[str]] = [[n for n in names if layer[n] == k] for k in range(count)]
    near: dict[str, list[str]] = {n: [] for n in names}
    for a, b in [*dag, *ties]:
        if a != b:
            near[a].append(b)
            near[b].append(a)

    def rank() -> dict[str, float]:
        return {n: (i + 0.5) / len(row) for row in rows for i, n in enumerate(row)}

    for sweep in range(8):  # barycenter ordering, down then up
        order = range(1, count) if sweep % 2 == 0 else range(count - 2, -1, -1)
        for k in order:
            pos = rank()
            side = {n for n in names if (layer[n] < k if sweep % 2 == 0 else layer[n] > k)}
            rows[k].sort(key=lambda n, pos=pos, side=side: _barycenter(n, near, pos, side))
    widths = [max(sizes[n][0] for n in row) for row in rows]
    placed: dict[str, Placed] = {}
    x = MARGIN
    for row, w in zip(rows, widths):
        y = MARGIN
        for n in row:
            bw, bh = sizes[n]
            placed[n] = Placed(x + (w - bw) / 2, y, bw, bh)
            y += bh + GAP_Y
        x += w + GAP_X
    tallest = max((sum(sizes[n][1] for n in row) + GAP_Y * (len(row) - 1) for row in rows), default=0.0)
    for row in rows:  # centre each layer, then pull toward the neighbours
        h = sum(sizes[n][1] for n in row) + GAP_Y * (len(row) - 1)
        for n in row:
            placed[n].y += (tallest - h) / 2
    for sweep in range(6):
        for row in rows if sweep % 2 == 0 else reversed(rows):
            want = [sum(placed[m].cy for m in near[n]) / len(near[n]) - placed[n].h / 2 if near[n] else placed[n].y
                    for n in row]
            _settle([placed[n] for n in row], want)
    low = min((p.y for p in placed.values()), default=MARGIN)
    for p in placed.values():
        p.y += MARGIN - low
    width = max((p.x + p.w for p in placed.values()), default=0.0) + MARGIN
    height = max((p.y + p.h for p in placed.values()), default=0.0) + MARGIN
    return placed, width, height


def _barycenter(n: str, near: dict[str, list[str]], pos: dict[str, float], side: set[str]) -> float:
    """Mean rank of ``n``'s neighbours in ``side`` (its own rank when it has none there)."""
    ref = [pos[m] for m in near[n] if m in side]
    return sum(ref) / len(ref) if ref else pos[n]


def _settle(boxes: list[Placed], want: list[float]) -> None:
    """Move the boxes of one layer (top to bottom, in this order) to the tops ``want`` as far as they can
    without overlapping: push down what overlaps, then up again by the mean excess (keeps the order)."""
    y = -1e18
    for p, w in zip(boxes, want):
        p.y = max(w, y)
        y = p.y + p.h + GAP_Y
    if boxes:
        shift = sum(p.y - w for p, w in zip(boxes, want)) / len(boxes)
        for p in boxes:
            p.y -= shift / 2
