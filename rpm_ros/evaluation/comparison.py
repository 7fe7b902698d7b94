"""
The comparison's report: the paper's tables, SAR's verdicts, the means and the seeds' spread.

What ``rpm-ros compare`` writes into ``compare.md`` from its rows (one per scene and method: the
fidelity and planning figures of :mod:`rpm_ros.evaluation.fidelity` and
:mod:`rpm_ros.evaluation.planning`), as Markdown.
"""

from __future__ import annotations

import numpy as np
from rpm_ros.evaluation.shares import difference_interval


def verdicts(rows: list[dict]) -> dict:
    """
    Return, per scene, whether SAR beats both baselines: Chamfer distance below, RoL above.

    With the values behind each verdict, and ``rol_difference``: SAR's RoL minus each
    baseline's with its 95 % interval (``difference_interval``); where the interval holds 0,
    the pairs cannot tell the two maps apart.
    """
    out = {}
    for scene in dict.fromkeys(r['scene'] for r in rows):
        by = {r['method']: r for r in rows if r['scene'] == scene}
        others = [m for m in by if m != 'sar']
        if 'sar' not in by or not others:
            raise ValueError(
                f'scene {scene!r}: a verdict needs SAR and a baseline, found {sorted(by)}'
            )
        sar = (by['sar']['rol_ok'], by['sar']['pairs'])
        out[scene] = {
            'chamfer': all(by['sar']['chamfer'] < by[m]['chamfer'] for m in others),
            'rol': all(by['sar']['rol'] > by[m]['rol'] for m in others),
            'values': {m: {'chamfer': by[m]['chamfer'], 'rol': by[m]['rol']} for m in by},
            'rol_difference': {
                m: list(difference_interval(sar, (by[m]['rol_ok'], by[m]['pairs'])))
                for m in others
            },
        }
    return out


def verdict_line(scene: str, v: dict) -> str:
    parts = []
    for key, name, fmt in (('chamfer', 'CD', '{:.3f} m'), ('rol', 'RoL', '{:.3f}')):
        vals = ', '.join(f'{m} ' + fmt.format(x[key]) for m, x in v['values'].items())
        others = [x[key] for m, x in v['values'].items() if m != 'sar']
        tied = (
            not v[key]
            and others
            and v['values']['sar'][key] == (min if key == 'chamfer' else max)(others)
        )
        parts.append(f'on {name}: {"yes" if v[key] else "no, tied" if tied else "no"} ({vals})')
    diffs = [
        f'{m} {d:+.3f} (95 %: {lo:+.3f} to '
        f'{hi:+.3f}{", not distinguishable" if lo <= 0 <= hi else ""})'
        for m, (d, lo, hi) in v['rol_difference'].items()
    ]
    return f'- {scene}: SAR best ' + '; '.join(parts) + "; SAR's RoL minus " + ', '.join(diffs)


def tables(rows: list[dict], verdicts: dict) -> str:
    """Return the paper's two tables, fidelity and planning, as Markdown."""
    fid = [
        '| scene | method | sigma_a | CD [m] | HD [m] | F-score | precision | recall |',
        '|---|---|---|---|---|---|---|---|',
    ]
    fid += [
        f'| {r["scene"]} | {r["method"]} | '
        f'{"-" if r["sigma_a"] is None else format(r["sigma_a"], ".3g")} | '
        f'{r["chamfer"]:.3f} | {r["hausdorff"]:.2f} | {r["fscore"]:.3f} | {r["precision"]:.3f} | '
        f'{r["recall"]:.3f} |'
        for r in rows
    ]
    plan = [
        '| scene | method | RoL [95 %] | LoR [95 %] | pairs | no path (radar map) | free cells '
        'not free in GT |',
        '|---|---|---|---|---|---|---|',
    ]
    plan += [
        f'| {r["scene"]} | {r["method"]} | {share(r, "rol")} | {share(r, "lor")} | {r["pairs"]} '
        '| '
        f'{r["no_path_radar"]} | {r["false_free"]:.3f} |'
        for r in rows
    ]
    text = 'Obstacle fidelity\n\n' + '\n'.join(fid) + '\n\nPlanning\n\n' + '\n'.join(plan) + '\n'
    if verdicts:
        lines = [verdict_line(s, v) for s, v in verdicts.items()]
        text += '\nSAR against the baselines\n\n' + '\n'.join(lines) + '\n'
    return text


MEAN_KEYS = ('chamfer', 'fscore', 'rol', 'lor', 'false_free')


def scene_means(rows: list[dict]) -> list[dict]:
    """
    Return each method's mean over the scenes of ``rows``: CD [m], F-score, RoL, LoR, false free.

    The figures the paper's table gives over its sequences; one row per method, in the rows'
    order, with the number of scenes behind it.
    """
    out = []
    for method in dict.fromkeys(r['method'] for r in rows):
        mine = [r for r in rows if r['method'] == method]
        out.append(
            {'method': method, 'scenes': len(mine),
             **{k: float(np.mean([r[k] for r in mine])) for k in MEAN_KEYS}}
        )
    return out


def mean_table(means: list[dict]) -> str:
    """Return :func:`scene_means` as Markdown, the figures beside which the paper's stand."""
    lines = [
        '| method | scenes | CD [m] | F-score | RoL | LoR | free cells not free in GT |',
        '|---|---|---|---|---|---|---|',
    ]
    lines += [
        f'| {m["method"]} | {m["scenes"]} | {m["chamfer"]:.3f} | {m["fscore"]:.3f} | '
        f'{m["rol"]:.3f} | {m["lor"]:.3f} | {m["false_free"]:.3f} |'
        for m in means
    ]
    return '\nMean over the scenes\n\n' + '\n'.join(lines) + '\n'


def paired_table(paired: dict) -> str:
    """
    Return a Markdown table per scene: SAR against each baseline on the same planning pairs.

    The pairs as :func:`rpm_ros.evaluation.planning.paired_planning` draws them.
    """
    lines = [
        '| scene | baseline | pairs | RoL SAR / baseline | pairs only SAR / only baseline gets '
        'right | '
        'McNemar p | LoR SAR / baseline | only SAR / only baseline | McNemar p |',
        '|---|---|---|---|---|---|---|---|---|',
    ]
    for scene, by in paired.items():
        for m, v in by.items():
            lines.append(
                f'| {scene} | {m} | {v["pairs"]} | {v["rol_a"]:.3f} / {v["rol_b"]:.3f} | '
                f'{v["rol_a_only"]} / {v["rol_b_only"]} | {v["rol_p"]:.2g} | {v["lor_a"]:.3f} / '
                f'{v["lor_b"]:.3f} | {v["lor_a_only"]} / {v["lor_b_only"]} | {v["lor_p"]:.2g} |'
            )
    return (
        '\nSAR against each baseline on the same pairs (free in the ground truth and in both '
        'maps)\n\n'
        + '\n'.join(lines)
        + '\n'
    )


def across_seeds(rows: list[dict], verdicts: dict) -> list[dict]:
    """
    Return, per scene and method, its figures over the seeds.

    Mean, sample standard deviation, min and max of CD, F and RoL, and (SAR's rows) in how many
    seeds SAR beat both baselines on CD and on RoL.
    """
    out = []
    groups = dict.fromkeys((r['base_scene'], r['method']) for r in rows)
    for base, method in groups:
        mine = [r for r in rows if (r['base_scene'], r['method']) == (base, method)]
        entry = {'scene': base, 'method': method, 'seeds': [r['scene_seed'] for r in mine]}
        for key in ('chamfer', 'fscore', 'rol'):
            v = np.array(
                [r[key] for r in mine], float
            )  # an empty map's CD is inf: its mean is inf too
            entry[key] = {
                'mean': float(v.mean()),
                'std': float(v.std(ddof=1)) if len(v) > 1 else 0.0,
                'min': float(v.min()),
                'max': float(v.max()),
            }
        if method == 'sar' and verdicts:
            entry['sar_best_chamfer'] = sum(bool(verdicts[r['scene']]['chamfer']) for r in mine)
            entry['sar_best_rol'] = sum(bool(verdicts[r['scene']]['rol']) for r in mine)
        out.append(entry)
    return out


def seed_table(spread: list[dict]) -> str:
    """Markdown: the across-seeds summary (mean +- sample standard deviation, and SAR's wins)."""
    lines = [
        '| scene | method | seeds | CD [m] | F-score | RoL | SAR best on CD / RoL |',
        '|---|---|---|---|---|---|---|',
    ]
    for e in spread:
        cells = [f'{e[k]["mean"]:.3f} +- {e[k]["std"]:.3f}' for k in ('chamfer', 'fscore', 'rol')]
        n = len(e['seeds'])
        wins = (
            f'{e["sar_best_chamfer"]} / {e["sar_best_rol"]} of {n}'
            if 'sar_best_chamfer' in e
            else ''
        )
        lines.append(
            f'| {e["scene"]} | {e["method"]} | {n} | ' + ' | '.join(cells) + f' | {wins} |'
        )
    return '\nAcross seeds (mean +- sample standard deviation)\n\n' + '\n'.join(lines) + '\n'


def share(row: dict, key: str) -> str:
    """``0.925 [0.880, 0.954]``: a planning share and its 95 % Wilson interval."""
    lo, hi = row[f'{key}_interval']
    return f'{row[key]:.3f} [{lo:.3f}, {hi:.3f}]'
