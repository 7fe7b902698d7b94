"""
Every bench script runs at a tiny size and prints the figures its documentation names.

And its figures agree with what the same run can check them against: a rate with its own
reference run, a fast map with its exact twin, a ratio with the figures it divides.
"""

import os
from pathlib import Path
import subprocess
import sys

import pytest


pytestmark = pytest.mark.slow  # graphs, benches and Dask: pytest -m 'not slow' leaves them out


ROOT = Path(__file__).resolve().parents[1]


def _bench(script: str, *args: str, timeout: int = 600) -> str:
    env = {**os.environ, 'PYTHONPATH': str(ROOT)}
    done = subprocess.run(
        [sys.executable, str(ROOT / 'bench' / script), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=ROOT,
    )
    assert done.returncode == 0, (
        f'bench/{script} exited {done.returncode}:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}'
    )
    return done.stdout


def _last_line_keys(text: str) -> dict:
    return dict(item.split('=', 1) for item in text.strip().splitlines()[-1].split())


def test_backprojection_bench_prints_its_rates_and_ratio():
    out = _bench(
        'backprojection.py', '--loops', '2', '--repeat', '1', '--kernels',
        'eager,exact,grouped,realtime',
    )
    keys = _last_line_keys(out)
    assert {
        'exact_cpu_updates_per_s', 'ratio_vs_eager', 'fast_fps', 'fast_ser_db', 'realtime_fps',
        'realtime_ser_db',
    } <= set(keys)
    # each kernel's sum against the float64 reference of the same frame: exact to float32
    # rounding, the accelerated kinds within their phase-error bound
    assert float(keys['exact_ser_db']) > 50 and float(keys['fast_ser_db']) > 20
    assert float(keys['realtime_ser_db']) > 15
    # the ratio is the two rates of this run: exact's rate over the eager reference's
    rates = {
        line.split('(')[0].strip(): float(line.split('M updates/s')[0].split()[-1])
        for line in out.splitlines()
        if 'M updates/s' in line
    }
    # the rates are printed to 0.1 M updates/s: the ratio from them is as exact as that
    assert float(keys['ratio_vs_eager']) == pytest.approx(
        rates['exact'] / rates['eager'], rel=0.01 + 0.06 / rates['eager']
    )
    assert float(keys['exact_cpu_updates_per_s']) == pytest.approx(rates['exact'] * 1e6, rel=0.01)
    # the roofline: the exact kernel's flops are its rate times its count, below the cores' peak
    gflops = float(keys['exact_cpu_updates_per_s']) * 31 / 1e9
    assert float(keys['exact_gflops']) == pytest.approx(gflops, rel=0.01, abs=0.06)
    assert 0 < float(keys['exact_share_of_peak']) < 1
    assert float(keys['exact_share_of_peak']) == pytest.approx(
        float(keys['exact_gflops']) / float(keys['cpu_peak_gflops']), rel=0.02, abs=0.002
    )


def test_range_fft_bench_prints_both_paddings_and_the_ratio_of_its_own_two_times():
    out = _bench('range_fft.py', '--loops', '2', '--repeat', '2', '--range-max', '6')
    keys = _last_line_keys(out)
    for u in (1, 2):
        every, cut = (float(keys[f'range_fft{k}_ms_upsample{u}']) for k in ('', '_cut'))
        assert float(keys[f'range_fft_cut_ratio_upsample{u}']) == pytest.approx(
            every / cut, rel=0.02
        )
    # 2x padding: 512 bins of 0.0296 m span 15.2 m; out to 6 m, the cell (0.1 m) and the array's
    # reach (under 0.2 m), in blocks of 4: 6.1 / 0.0296 = 206 bins at least, 6.3 / 0.0296 = 213 at
    # most, and 3 more
    line = next(x for x in out.splitlines() if x.startswith('upsample 2:'))
    kept = int(line.split('the ')[1].split()[0])
    assert 'every bin (512)' in line and 206 <= kept <= 216 and kept % 4 == 0


def test_simulate_bench_prints_its_times_against_the_clean_preset_and_the_synthesis_ratio():
    out = _bench('simulate.py', '--loops', '2', '--duration', '0.3')
    keys = _last_line_keys(out)
    assert 'synthesis, 2 loops x 800 scatterers: direct' in out and float(keys['loops2_s']) > 0
    assert float(keys['loops2_realistic_vs_clean']) == pytest.approx(
        float(keys['loops2_s']) / float(keys['loops2_clean_s']), rel=0.02
    )


def test_link_budget_bench_prints_the_noise_that_matches_the_link_budget_per_range():
    out = _bench('link_budget.py', '--ranges', '2,4')
    keys = _last_line_keys(out)
    assert 'reference design: 10 m^2 at 150 m' in out and '| 4 |' in out
    assert float(keys['noise_std']) > 0
    two, four = float(keys['noise_std_link_2m']), float(keys['noise_std_link_4m'])
    assert two > 0 and four == pytest.approx(two, rel=0.1)  # walls in height: one level


def test_pipeline_bench_runs_the_real_time_setting_offline_in_one_process_and_in_one_per_node(
    tmp_path,
):
    pytest.importorskip('rclpy')
    tiny = ['pipeline.py', '--duration', '0.6', '--loops', '2', '--out', str(tmp_path)]
    keys = _last_line_keys(_bench(*tiny, '--backends', 'realtime'))
    rtf = {k: float(v) for k, v in keys.items() if k.endswith('rtf')}
    assert {
        f'realtime_{kind}{n}_rtf'
        for kind in ('offline', 'graph', 'processes')
        for n in (1, 2)
    } | {'graph_two_radar_rtf', 'offline_two_radar_rtf'} == set(rtf)
    assert all(v > 0 for v in rtf.values())
    assert rtf['graph_two_radar_rtf'] == pytest.approx(
        rtf['realtime_graph2_rtf'], abs=1e-3
    )
    # the graph processes' CPU time per recorded second, in the steady state: something, and no
    # more than the cores can give at this real-time factor (a replay long enough for the nodes'
    # /diagnostics to report past the warm-up)
    longer = _bench(
        'pipeline.py', '--duration', '4', '--loops', '2', '--out', str(tmp_path / 'longer'),
        '--backends', 'realtime', '--kinds', 'graph',
    )
    keys = _last_line_keys(longer)
    cores = float(keys['graph_two_radar_cpu_cores'])
    assert 0.05 < cores < os.cpu_count() * max(1.0, float(keys['graph_two_radar_rtf'])) * 1.5
    # the executor's thread is one of the process's: some of its CPU time, not more
    assert 0.0 < float(keys['graph_two_radar_executor_cores']) < cores
    # the map's latency: no less than the focus delay (two frames of 0.1 s) it waits for
    latency = float(keys['graph_latency_p95_s'])
    assert 0.2 <= latency < 30.0, latency
    # the real-time setting's map against exact back-projection, on the same simulated run
    out = _bench(*tiny, '--backends', 'exact,realtime', '--kinds', 'offline')
    keys = _last_line_keys(out)
    delta_f, delta_cd = float(keys['map_delta_f']), float(keys['map_delta_cd_m'])
    assert abs(delta_f) <= 0.1 and abs(delta_cd) <= 0.2  # the real-time map is exact's twin
    assert 'kernel' in out and 'range_fft' in out  # the stage table


def test_fanout_bench_finds_the_serial_and_the_fanned_tables_identical(tmp_path):
    keys = _last_line_keys(
        _bench(
            'fanout.py',
            '--duration',
            '0.5',
            '--loops',
            '2',
            '--pairs',
            '5',
            '--scenes',
            'corridor',
            '--out',
            str(tmp_path),
        )
    )
    assert keys['identical_tables'] == 'True' and float(keys['speedup']) > 0


def test_antenna_ablation_bench_maps_one_to_four_chips(tmp_path):
    out = _bench(
        'antenna_ablation.py',
        '--duration',
        '1',
        '--loops',
        '2',
        '--pairs',
        '5',
        '--workers',
        '1',
        '--out',
        str(tmp_path),
    )
    keys = {k: float(v) for k, v in _last_line_keys(out).items()}
    assert set(keys) == {'f_1chips', 'f_2chips', 'f_3chips', 'f_4chips', 'f_ratio_4_vs_1'}
    assert all(0.0 <= keys[f'f_{n}chips'] <= 1.0 for n in range(1, 5))
    assert keys['f_ratio_4_vs_1'] * max(keys['f_1chips'], 1e-9) == pytest.approx(
        keys['f_4chips'], abs=1e-3 * max(1.0, keys['f_ratio_4_vs_1'])
    )
    assert (tmp_path / 'ablation.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_long_run_bench_samples_the_graphs_memory_over_laps_of_a_looped_run(tmp_path):
    pytest.importorskip('rclpy')
    keys = _last_line_keys(
        _bench(
            'long_run.py',
            '--minutes',
            '0.5',
            '--duration',
            '0.6',
            '--loops',
            '2',
            '--sample',
            '5',
            '--warm',
            '0.1',
            '--out',
            str(tmp_path),
        )
    )
    assert int(keys['laps']) >= 2 and int(keys['frames']) > 0
    assert 100 < float(keys['rss_warm_mb']) <= float(keys['peak_mb'])


def test_gpu_script_dry_run_maps_on_the_cpu_and_prints_its_figures(tmp_path):
    done = subprocess.run(['bash', str(ROOT / 'bench' / 'gpu.sh'), 'dry-run', str(tmp_path)],
                          capture_output=True, text=True, timeout=900, cwd=ROOT,
                          env={**os.environ, 'PYTHON': sys.executable})
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    keys = _last_line_keys(done.stdout)
    assert keys['device'] == 'cpu' and float(keys['exact_map_f_vs_cpu']) == 1.0
    assert float(keys['grouped_two_radar_rtf']) > 0 and float(keys['exact_two_radar_rtf']) > 0
    assert 'exact_cpu_updates_per_s=' in done.stdout


def test_the_c_kernels_built_for_aarch64_agree_with_this_machines_under_qemu():
    sys.path.insert(0, str(ROOT / 'bench'))
    import arm_check

    if arm_check.tools() is None:
        pytest.skip('no aarch64-linux-gnu-gcc and qemu-aarch64 here (.ci/run installs them)')
    keys = _last_line_keys(_bench('arm_check.py'))
    ser = {k[4:-7]: float(v) for k, v in keys.items() if k.endswith('_ser_db')}
    assert set(ser) == {
        'backproject', 'backproj_slots', 'group_dft', 'grouped', 'range_prep', 'rows_times',
        'iq_to_complex', 'synthesize',
    }
    # float32 arithmetic in another order (x86's SIMD paths, aarch64's loops): above the 50 dB the
    # kernels keep against float64; the conversions are exact
    assert min(ser['backproject'], ser['backproj_slots'], ser['grouped']) > 60
    assert min(ser['group_dft'], ser['range_prep'], ser['rows_times'], ser['synthesize']) > 100
    assert ser['iq_to_complex'] == float('inf')
    assert keys['arm_range_fft_fused'] == 'False'  # no AVX2 there: the three steps apart
