"""Cascade designs: the presets' stage inputs, validation, and fitting a design to features."""

from __future__ import annotations

import pytest

from propwatch.errors import InvalidValueError
from propwatch.models.cascade import Cascade
from propwatch.models.features import FeatureConfig
from propwatch.models.presets import PRESETS, Design, design

_HISTORY = {"trim_history", "trim_history_size", "log_trim_history_size", "cross_history", "log_bands_history"}


def test_paper_preset_is_the_papers_cascade() -> None:
    """Every stage takes exactly the paper's 222 features (the feature layout itself), with C
    0.1, one MLP and no trim history; the cross block reaches only the rotor stage."""
    paper = Cascade(preset="paper")
    names = FeatureConfig().names
    assert len(names) == 222
    for stage in ("type", "size", "rotor"):
        assert paper.input_names(stage) == names
    assert (paper.design.svm_c, paper.design.mlp_members, paper.trim_windows) == (0.1, 1, 0)
    cross = Cascade(FeatureConfig(cross=True), "paper")
    assert cross.input_names("type") == names and len(cross.input_names("rotor")) == 390


def test_default_and_portable_presets() -> None:
    default, portable = PRESETS["default"], PRESETS["portable"]
    assert default.trim_windows == 50 and portable.trim_windows == 0
    for stage in ("type", "size", "rotor"):
        kept = [n for n in default.inputs(stage) if n not in _HISTORY]
        assert list(portable.inputs(stage)) == kept, stage
    assert "trim_history" in default.rotor_inputs and "trim_history" not in default.type_inputs
    assert Cascade().input_names("type")[-3:] == ("|trim_history:roll|", "|trim_history:pitch|", "|trim_history:yaw|")
    assert "cross_history" not in Cascade().design.for_features(FeatureConfig()).rotor_inputs
    cross = Cascade(FeatureConfig(cross=True)).input_names("rotor")  # the averaged correlations last
    assert cross[-168:] == tuple(f"mean({n})" for n in cross[210:378]) and cross[-168] == "mean(acc_x*gyro_z@1-6Hz)"
    imu = Cascade(FeatureConfig(signals=("acc", "gyro")))
    assert imu.design.rotor_inputs == ("log_bands",) and not imu.uses_trim_history


def test_the_family_stage_takes_the_type_inputs_and_the_averaged_bands() -> None:
    """The default family stage is the type stage's inputs plus the log band energies averaged
    over the trim history's windows; a design that cannot feed all of it has none."""
    default = PRESETS["default"]
    assert default.family_inputs == (*default.type_inputs, "log_bands_history")
    assert PRESETS["portable"].family_inputs == () == PRESETS["paper"].family_inputs
    names = Cascade().input_names("family")
    assert names[-210:] == tuple(f"mean({n})" for n in names[:210]) and names[0] == "log(acc_x@1-6Hz)"
    assert Cascade(FeatureConfig(signals=("acc", "gyro"))).design.family_inputs == ()  # no torque, no history
    old = default.to_dict()
    del old["family_inputs"]  # a design of format 11 and older
    assert Design.from_dict(old).family_inputs == ()


def test_design_validation_and_round_trip() -> None:
    d = design("default")
    assert Design.from_dict(d.to_dict()) == d
    with pytest.raises(InvalidValueError, match="unknown cascade preset 'fancy'"):
        Cascade(preset="fancy")
    with pytest.raises(InvalidValueError, match="unknown input block"):
        Design("x", ("bands", "wavelets"), ("bands",), ("bands",))
    with pytest.raises(InvalidValueError, match="distinct input blocks"):
        Design("x", ("bands", "bands"), ("bands",), ("bands",))
    with pytest.raises(InvalidValueError, match="distinct input blocks"):
        Design("x", (), ("bands",), ("bands",))
    for bad, match in (({"svm_c": 0.0}, "C must be positive"), ({"mlp_members": 0}, "mlp_members"),
                       ({"trim_windows": -1}, "trim_windows")):
        with pytest.raises(InvalidValueError, match=match):
            Design("x", ("bands",), ("bands",), ("bands",), **bad)
    torque_only = Design("t", ("torque_moments",), ("bands",), ("bands",))
    with pytest.raises(InvalidValueError, match="feed none of the type stage's inputs"):
        Cascade(FeatureConfig(signals=("acc", "gyro")), torque_only)
    with pytest.raises(InvalidValueError, match="bad cascade design"):
        Design.from_dict({"name": "x"})
