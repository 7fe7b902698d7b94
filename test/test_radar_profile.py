import json

import pytest

from rpm_ros.errors import ConfigError
from rpm_ros.radar.profile import SPEED_OF_LIGHT, ChirpProfile


def test_default_profile_derives_the_papers_numbers():
    p = ChirpProfile()
    assert p.bandwidth == pytest.approx(79e12 * 256 / 8e6)          # 2.528 GHz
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
    path = p.write_mmwave_json(tmp_path / "radar.mmwave.json")
    assert ChirpProfile.from_mmwave_json(path) == p


def _json_with(tmp_path, edit):
    doc = ChirpProfile().to_mmwave_json()
    edit(doc["mmWaveDevices"][0]["rfConfig"])
    path = tmp_path / "bad.mmwave.json"
    path.write_text(json.dumps(doc))
    return path


def test_missing_required_field_names_file_and_field(tmp_path):
    path = _json_with(tmp_path, lambda rf: rf["rlProfiles"][0]["rlProfileCfg_t"].pop("numAdcSamples"))
    with pytest.raises(ConfigError, match=r"bad\.mmwave\.json.*numAdcSamples"):
        ChirpProfile.from_mmwave_json(path)


def test_missing_idle_and_adc_start_take_documented_defaults(tmp_path):
    def drop(rf):
        cfg = rf["rlProfiles"][0]["rlProfileCfg_t"]
        cfg.pop("idleTimeConst_usec"), cfg.pop("adcStartTimeConst_usec")
    doc = json.loads(json.dumps(ChirpProfile(idle_us=9.0).to_mmwave_json()))
    for dev in doc["mmWaveDevices"]:
        drop(dev["rfConfig"])
    path = tmp_path / "d.mmwave.json"
    path.write_text(json.dumps(doc))
    p = ChirpProfile.from_mmwave_json(path)
    assert (p.idle_us, p.adc_start_us) == (5.0, 6.0)


def test_out_of_range_field_is_rejected_with_value(tmp_path):
    path = _json_with(tmp_path, lambda rf: rf["rlProfiles"][0]["rlProfileCfg_t"].update(startFreqConst_GHz=60))
    with pytest.raises(ConfigError, match=r"bad\.mmwave\.json.*start_freq_ghz.*60"):
        ChirpProfile.from_mmwave_json(path)


def test_sampling_longer_than_ramp_is_rejected():
    with pytest.raises(ConfigError, match="ramp_end_us"):
        ChirpProfile(ramp_end_us=30.0)


def test_non_numeric_field_is_rejected(tmp_path):
    path = _json_with(tmp_path, lambda rf: rf["rlFrameCfg_t"].update(numLoops="many"))
    with pytest.raises(ConfigError, match="numLoops.*'many'"):
        ChirpProfile.from_mmwave_json(path)


def test_devices_that_disagree_are_reported(tmp_path):
    doc = ChirpProfile().to_mmwave_json()
    doc["mmWaveDevices"][2]["rfConfig"]["rlFrameCfg_t"]["numLoops"] = 32
    path = tmp_path / "x.mmwave.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ConfigError, match=r"mmWaveDevices\[2\].*num_loops"):
        ChirpProfile.from_mmwave_json(path)


def test_invalid_json_and_missing_file_name_the_path(tmp_path):
    bad = tmp_path / "broken.mmwave.json"
    bad.write_text("{not json")
    with pytest.raises(ConfigError, match="broken.mmwave.json.*not valid JSON"):
        ChirpProfile.from_mmwave_json(bad)
    with pytest.raises(ConfigError, match="nothere.json.*not found"):
        ChirpProfile.from_mmwave_json(tmp_path / "nothere.json")
