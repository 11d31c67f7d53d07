"""Print research/vb/campaign.jsonl as a table."""

import json
from pathlib import Path

rows = [json.loads(l) for l in open(Path(__file__).parent / "campaign.jsonl") if l.strip()]
for r in rows:
    ratio = r["bound_ratio_max"]
    print(
        f"{r['label']:36s} h={r['step']:<7g} t_end={r['t_end']:8.3f} {'completed' if r['completed'] else 'STOPPED':9s} "
        f"ratio={ratio if ratio is None else f'{ratio:.4g}'} L2={r['L2_error'] or 0:.4g} Linf={r['Linf_error'] or 0:.4g} "
        f"T={r['peak_thrust'] or 0:.4g} wall={r['wall_s']:.0f}s  {'' if r['completed'] else r['stop_reason'][:110]}"
    )
