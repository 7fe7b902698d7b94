import json

import pytest
from rpm_ros.errors import ConfigError
from rpm_ros.radar.profile import ChirpProfile, SPEED_OF_LIGHT


def test_default_profile_derives_the_papers_numbers():
    p = ChirpProfile()
    assert p.bandwidth == pytest.approx(79e12 * 256 / 8e6)  # 2.528 GHz
    assert p.range_resolution == pytest.approx(SPEED_OF_LIGHT / (2 * 2.528e9))
    assert p.range_resolution == pytest.approx(0.0593, abs=1e-4)
    assert p.max_range == pytest.approx(15.18, abs=0.01)
    assert p.chirp_interval == pytest.approx(45e-6)
    assert p.first_sample_freq == pytest.approx(77e9 + 79e12 * 6e-6)
    assert p.centre_sample_freq == pytest.approx(77e9 + 79e12 * (6e-6 + 255 / 16e6))
    assert p.frame_bytes_per_chip == 256 * 12 * 64 * 4 * 2 * 2
    assert p.frame_active_time == pytest.approx(64 * 12 * 45e-6)


def test_chirp_start_times_follow_loop_then_slot_order():
    t = ChirpProfile(num_loops=3).chirp_start_times()
    assert t.shape == (3, 12)
    assert t[0, 0] == 0.0
    assert t[0, 1] == pytest.approx(45e-6)
    assert t[2, 5] == pytest.approx((2 * 12 + 5) * 45e-6)


def test_mmwave_json_round_trip(tmp_path):
    p = ChirpProfile(num_loops=8, slope_mhz_us=60.0, idle_us=7.0)
    path = p.write_mmwave_json(tmp_path / 'radar.mmwave.json')
    assert ChirpProfile.from_mmwave_json(path) == p


def _json_with(tmp_path, edit):
    doc = ChirpProfile().to_mmwave_json()
    edit(doc['mmWaveDevices'][0]['rfConfig'])
    path = tmp_path / 'bad.mmwave.json'
    path.write_text(json.dumps(doc))
    return path


def test_missing_required_field_names_file_and_field(tmp_path):
    path = _json_with(
        tmp_path, lambda rf: rf['rlProfiles'][0]['rlProfileCfg_t'].pop('numAdcSamples')
    )
    with pytest.raises(ConfigError, match=r'bad\.mmwave\.json.*numAdcSamples'):
        ChirpProfile.from_mmwave_json(path)


def test_missing_idle_and_adc_start_take_documented_defaults(tmp_path):
    def drop(rf):
        cfg = rf['rlProfiles'][0]['rlProfileCfg_t']
        cfg.pop('idleTimeConst_usec'), cfg.pop('adcStartTimeConst_usec')

    doc = json.loads(json.dumps(ChirpProfile(idle_us=9.0).to_mmwave_json()))
    for dev in doc['mmWaveDevices']:
        drop(dev['rfConfig'])
    path = tmp_path / 'd.mmwave.json'
    path.write_text(json.dumps(doc))
    p = ChirpProfile.from_mmwave_json(path)
    assert (p.idle_us, p.adc_start_us) == (5.0, 6.0)


def test_out_of_range_field_is_rejected_with_value(tmp_path):
    path = _json_with(
        tmp_path, lambda rf: rf['rlProfiles'][0]['rlProfileCfg_t'].update(startFreqConst_GHz=60)
    )
    with pytest.raises(ConfigError, match=r'bad\.mmwave\.json.*start_freq_ghz.*60'):
        ChirpProfile.from_mmwave_json(path)


def test_sampling_longer_than_ramp_is_rejected():
    with pytest.raises(ConfigError, match='ramp_end_us'):
        ChirpProfile(ramp_end_us=30.0)


def test_non_numeric_field_is_rejected(tmp_path):
    path = _json_with(tmp_path, lambda rf: rf['rlFrameCfg_t'].update(numLoops='many'))
    with pytest.raises(ConfigError, match="numLoops.*'many'"):
        ChirpProfile.from_mmwave_json(path)


def test_devices_that_disagree_are_reported(tmp_path):
    doc = ChirpProfile().to_mmwave_json()
    doc['mmWaveDevices'][2]['rfConfig']['rlFrameCfg_t']['numLoops'] = 32
    path = tmp_path / 'x.mmwave.json'
    path.write_text(json.dumps(doc))
    with pytest.raises(ConfigError, match=r'mmWaveDevices\[2\].*num_loops'):
        ChirpProfile.from_mmwave_json(path)


def test_invalid_json_and_missing_file_name_the_path(tmp_path):
    bad = tmp_path / 'broken.mmwave.json'
    bad.write_text('{not json')
    with pytest.raises(ConfigError, match='broken.mmwave.json.*not valid JSON'):
        ChirpProfile.from_mmwave_json(bad)
    with pytest.raises(ConfigError, match='nothere.json.*not found'):
        ChirpProfile.from_mmwave_json(tmp_path / 'nothere.json')


# TI's cascade MIMO chirp table, as mmWave Studio writes it for four devices: chirp c (0..11) fires
# TX12 - c in
# TI's numbering (TX id 11 - c), TX ids 3d..3d+2 on device d, txEnable a hex string per chirp entry
def _ti_json(order=tuple(range(11, -1, -1)), entries=None):
    devices = []
    for d in range(4):
        chirps = (
            entries[d]
            if entries
            else [
                {
                    'rlChirpCfg_t': {
                        'chirpStartIdx': c,
                        'chirpEndIdx': c,
                        'profileId': 0,
                        'startFreqVar_MHz': 0.0,
                        'txEnable': hex(1 << (tx - 3 * d)) if tx // 3 == d else '0x0',
                    }
                }
                for c, tx in enumerate(order)
            ]
        )
        devices.append(
            {
                'mmWaveDeviceId': d,
                'rfConfig': {
                    'rlProfiles': [
                        {
                            'rlProfileCfg_t': {
                                'startFreqConst_GHz': 77.0,
                                'freqSlopeConst_MHz_usec': 79.0,
                                'numAdcSamples': 256,
                                'digOutSampleRate': 8000,
                                'idleTimeConst_usec': 5,
                                'adcStartTimeConst_usec': 6,
                                'rampEndTime_usec': 40,
                                'rxGain_dB': 30,
                            }
                        }
                    ],
                    'rlFrameCfg_t': {
                        'numLoops': 64,
                        'framePeriodicity_msec': 100,
                        'chirpStartIdx': '0x0',
                        'chirpEndIdx': '0xb',
                    },
                    'rlChirps': chirps,
                },
            }
        )
    return {'mmWaveDevices': devices}


def test_the_capture_s_chirp_table_is_read_from_hex_strings_and_ti_s_cascade_order_accepted(
    tmp_path,
):
    from rpm_ros.radar.profile import firing_order

    path = tmp_path / 'capture.mmwave.json'
    path.write_text(json.dumps(_ti_json()))
    problems = []
    profile = ChirpProfile.from_mmwave_json(path, problems)
    assert profile.n_tx_slots == 12 and problems == []
    assert firing_order(_ti_json()['mmWaveDevices'], path, profile) == tuple(range(11, -1, -1))
    ranged = _ti_json(
        entries=[
            [{'rlChirpCfg_t': {'chirpStartIdx': '0x0', 'chirpEndIdx': '0xb', 'txEnable': '0x0'}}]
            for _ in range(3)
        ]
        + [[{'rlChirpCfg_t': {'chirpStartIdx': '0x0', 'chirpEndIdx': '0xb', 'txEnable': '0x0'}}]]
    )
    with pytest.raises(
        ConfigError, match=r'chirp 0 \(TDM slot 0\) fires no TX; TI.s cascade order fires TX id 11'
    ):
        ChirpProfile.from_mmwave_json(_write(tmp_path / 'none.mmwave.json', ranged))


def _write(path, doc):
    path.write_text(json.dumps(doc))
    return path


def test_a_capture_that_fires_another_order_is_refused_by_file_chirp_and_tx(tmp_path):
    swapped = list(range(11, -1, -1))
    swapped[0], swapped[1] = swapped[1], swapped[0]
    path = _write(tmp_path / 'swapped.mmwave.json', _ti_json(tuple(swapped)))
    with pytest.raises(
        ConfigError,
        match=r'swapped.mmwave.json: chirp 0 \(TDM slot 0\) fires TX id 10 \(TX11 in '
        r"TI's numbering\).*here TX id 11",
    ):
        ChirpProfile.from_mmwave_json(path)
    doc = _ti_json()
    # TX ids 0 and 1
    doc['mmWaveDevices'][0]['rfConfig']['rlChirps'][11]['rlChirpCfg_t']['txEnable'] = '0x3'
    with pytest.raises(ConfigError, match=r'chirp 11 fires 2 TX \(TX id 0, TX id 1\)'):
        ChirpProfile.from_mmwave_json(_write(tmp_path / 'two.mmwave.json', doc))
    doc['mmWaveDevices'][0]['rfConfig']['rlChirps'][11]['rlChirpCfg_t']['txEnable'] = 'one'
    with pytest.raises(
        ConfigError, match=r"rlChirps\[11\].txEnable must be a non-negative integer.*'one'"
    ):
        ChirpProfile.from_mmwave_json(_write(tmp_path / 'bad.mmwave.json', doc))


def test_a_capture_without_a_chirp_table_says_what_it_assumed(tmp_path):
    import numpy as np
    from rpm_ros.radar.capture import Capture
    from rpm_ros.radar.capture_writer import CaptureWriter

    writer = CaptureWriter(
        tmp_path,
        ChirpProfile(num_loops=1, num_samples=64, ramp_end_us=20.0),
        n_chips=1,
        start_time=5.0,
    )
    writer.write(np.zeros((1, 12, 4, 64, 2), np.int16))
    writer.close()
    json_path = next(tmp_path.glob('*.mmwave.json'))
    assert Capture(tmp_path).problems == []  # rpm_ros writes the table (TI's order)
    doc = json.loads(json_path.read_text())
    for dev in doc['mmWaveDevices']:
        del dev['rfConfig']['rlChirps']
    json_path.write_text(json.dumps(doc))
    assert any(
        "no rlChirps chirp table; assumed TI's cascade order" in p
        for p in Capture(tmp_path).problems
    )


def test_the_written_chirp_configuration_reads_as_the_papers_reference_parser_reads_studios(
    tmp_path,
):
    """Check the rules of rpl-cmu/rpm's RadarParam: literal_eval of rxGain_dB, sums of others."""
    from ast import literal_eval

    written = ChirpProfile(rx_gain_db=30.0).write_mmwave_json(tmp_path / 'radar0.mmwave.json')
    assert ChirpProfile.from_mmwave_json(written) == ChirpProfile(rx_gain_db=30.0)
    doc = json.loads(written.read_text())
    cfg = doc['mmWaveDevices'][0]['rfConfig']
    profile, frame = cfg['rlProfiles'][0]['rlProfileCfg_t'], cfg['rlFrameCfg_t']
    assert profile['rxGain_dB'] == '0x1E' and float(literal_eval(profile['rxGain_dB'])) == 30.0
    numbers = (
        'startFreqConst_GHz', 'freqSlopeConst_MHz_usec', 'digOutSampleRate',
        'idleTimeConst_usec', 'adcStartTimeConst_usec', 'rampEndTime_usec',
    )
    for key in numbers:
        assert isinstance(profile[key], (int, float)) and not isinstance(profile[key], bool), key
    assert int(profile['numAdcSamples']) == 256 and int(frame['numLoops']) == 64
    assert all(c['rlChirpCfg_t']['txEnable'].startswith('0x') for c in cfg['rlChirps'])
