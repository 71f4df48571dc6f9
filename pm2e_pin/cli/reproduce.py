"""``pm2e reproduce``: the thesis's published results recomputed from the bundled models (text,
``--json`` or ``--markdown``, the source of docs/thesis-reproduction.md). Exit status 1 if an
item regressed."""
from __future__ import annotations

import json

from ..files import write_atomic


def run(args) -> int:
    from ..studies import reproduction as R
    from ..studies.reproduction_report import to_json, to_markdown
    from .common import check_output_paths

    if args.output:
        models = R.models_dir(args.models)
        check_output_paths(args, inputs=[("a model file it reads", str(f)) for f in models.iterdir() if f.is_file()])
    items = R.reproduce(args.models)
    if args.json:
        text = json.dumps(to_json(items), indent=2, allow_nan=False) + "\n"
    elif args.markdown:
        text = to_markdown(items)
    else:
        width = max(len(i.item) for i in items)
        lines = [f"{i.item.ljust(width)}  {i.status:<21}  {i.agree}" for i in items]
        counts = {s: sum(i.status == s for i in items) for s in R.STATUSES}
        lines.append(", ".join(f"{n} {s}" for s, n in counts.items()) + f" ({len(items)} items; details: "
                     "--markdown or --json)")
        text = "\n".join(lines) + "\n"
    if args.output:
        write_atomic(args.output, text)
    else:
        print(text, end="")
    return 1 if R.any_regressed(items) else 0


def add_parser(sub) -> None:
    p = sub.add_parser("reproduce", help="recompute the thesis's published results from the bundled models and "
                       "compare them with the printed values")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="a list of objects: item, entries, agree, status, note")
    fmt.add_argument("--markdown", action="store_true", help="the document docs/thesis-reproduction.md")
    p.add_argument("--models", metavar="DIR", help="the bundled models/ directory (default: ./models, else the "
                   "source tree's)")
    p.add_argument("-o", "--output", metavar="FILE", help="write to FILE (atomically) instead of printing")
    p.set_defaults(func=run)
