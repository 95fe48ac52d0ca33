"""``osl tree``: a strategy's behaviour tree as py_trees' ASCII text, a matplotlib picture (no
graphviz binary needed) and a .dot file.

The picture is laid out left to right: depth along x, the leaves one per row in tick order (the order
of the ASCII rendering), each composite centred on its children.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import py_trees
from matplotlib.figure import Figure
from matplotlib.patches import FancyBboxPatch

from autonomy.strategies import STRATEGIES, create_tree
from scenarios import catalog

SYMBOLS = {py_trees.composites.Selector: "?", py_trees.composites.Sequence: "→", py_trees.composites.Parallel: "‖"}
STYLE = {  # face, edge
    "?": ("#fde9c9", "#c77c02"), "→": ("#d7e8fb", "#1f5fa8"), "‖": ("#e4d9f5", "#5b3a99"),
    "condition": ("#e3f4e1", "#2e7d32"), "action": ("#f2f2f2", "#555555"),
}
COLUMN_IN, ROW_IN, BOX_W, BOX_H = 2.5, 0.42, 0.86, 0.7


def kind(node: py_trees.behaviour.Behaviour) -> str:
    for cls, symbol in SYMBOLS.items():
        if isinstance(node, cls):
            return symbol
    return "condition" if node.name.endswith("?") else "action"


def label(node: py_trees.behaviour.Behaviour) -> str:
    k = kind(node)
    return f"{k}  {node.name}" if k in SYMBOLS.values() else node.name


def layout(root: py_trees.behaviour.Behaviour) -> dict[int, tuple[int, float]]:
    """id(node) -> (depth, row): leaves on consecutive rows, a composite at the mean of its children."""
    where: dict[int, tuple[int, float]] = {}
    next_row = 0

    def place(node: py_trees.behaviour.Behaviour, depth: int) -> float:
        nonlocal next_row
        if not node.children:
            row = float(next_row)
            next_row += 1
        else:
            rows = [place(child, depth + 1) for child in node.children]
            row = (rows[0] + rows[-1]) / 2
        where[id(node)] = (depth, row)
        return row

    place(root, 0)
    return where


def draw_tree(root: py_trees.behaviour.Behaviour, path: str | Path, title: str = "") -> Path:
    """Write a PNG (or any format matplotlib knows from the suffix) of the tree to ``path``."""
    path = Path(path)
    where = layout(root)
    depth = max(d for d, _ in where.values()) + 1
    rows = max(r for _, r in where.values()) + 1
    fig = Figure(figsize=(depth * COLUMN_IN, rows * ROW_IN + 0.8))
    ax = fig.add_subplot()
    ax.set_xlim(-0.05, depth)
    ax.set_ylim(rows - 0.4, -0.6 - (0.6 if title else 0))
    ax.axis("off")
    nodes = list(root.iterate())
    for node in nodes:
        d, r = where[id(node)]
        for child in node.children:
            cd, cr = where[id(child)]
            ax.plot([d + BOX_W, d + BOX_W + (1 - BOX_W) / 2, d + BOX_W + (1 - BOX_W) / 2, cd],
                    [r, r, cr, cr], color="#999999", lw=0.8, zorder=1)
    for node in nodes:
        d, r = where[id(node)]
        face, edge = STYLE[kind(node)]
        ax.add_patch(FancyBboxPatch((d, r - BOX_H / 2), BOX_W, BOX_H, boxstyle="round,pad=0,rounding_size=0.12",
                                    facecolor=face, edgecolor=edge, lw=1.0, zorder=2, mutation_aspect=1 / COLUMN_IN))
        ax.text(d + 0.04, r, label(node), va="center", ha="left", fontsize=8.5, zorder=3,
                fontweight="bold" if node.children else "normal")
    if title:
        ax.text(0, -1.0, title, fontsize=12, fontweight="bold", va="center")
    legend = "?  selector    →  sequence    ‖  parallel    green: condition    grey: action"
    ax.text(depth, rows - 0.45, legend, fontsize=7.5, ha="right", va="bottom", color="#555555")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    return path


def dot_text(root: py_trees.behaviour.Behaviour) -> str:
    """The tree in graphviz's dot language (py_trees' own rendering; pydot writes text only)."""
    return py_trees.display.dot_tree(root).to_string()


def tree_command(args: argparse.Namespace) -> int:
    scenario = catalog.load_scenario(args.scenario, args.scenario_dir)
    tree = create_tree(args.strategy, scenario.search, scenario.strategy)
    print(py_trees.display.ascii_tree(tree.root))
    picture = draw_tree(tree.root, Path(args.out or f"runs/tree/tree-{args.strategy}.png"),
                        title=f"{tree.root.name} ({scenario.id})")
    dot = picture.with_suffix(".dot")
    dot.write_text(dot_text(tree.root), encoding="utf-8")
    print(f"wrote {picture} and {dot}")
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser("tree", help="print a strategy's behaviour tree and draw it (PNG and .dot)")
    p.add_argument("--strategy", choices=sorted(STRATEGIES), default="hybrid")
    p.add_argument("--scenario", default="s3", help="scenario whose parameters configure the tree (default s3)")
    p.add_argument("--out", metavar="PNG",
                   help="picture path (default runs/tree/tree-STRATEGY.png); the .dot goes beside it")
    p.set_defaults(handler=tree_command)
