import pytest
from hypothesis import given
from hypothesis import strategies as st

from propwatch.errors import InvalidValueError
from propwatch.labels import DamageLabel


@pytest.mark.parametrize(
    ("text", "type_", "cut", "rotor", "family"),
    [
        ("none", "none", None, None, "none"),
        ("symmetric:20:20@1", "symmetric", (20.0, 20.0), 1, "sym_asym"),
        ("asymmetric:0:15@1", "asymmetric", (0.0, 15.0), 1, "sym_asym"),
        ("longitudinal:30:30@2", "longitudinal", (30.0, 30.0), 2, "longitudinal"),
    ],
)
def test_parse_cli_syntax(text, type_, cut, rotor, family):
    label = DamageLabel.parse(text)
    assert (label.type, label.cut_mm, label.rotor, label.family) == (type_, cut, rotor, family)
    assert str(label) == text


def test_sum_and_difference_of_cuts():
    label = DamageLabel.parse("asymmetric:10:15@3")
    assert label.cut_sum_mm == 25.0
    assert label.cut_diff_mm == 5.0
    assert DamageLabel.none().cut_sum_mm == 0.0


def test_severity_labels_keep_value_and_unit():
    label = DamageLabel.parse("asymmetric:severity=10%@3")
    assert (label.severity, label.severity_unit, label.rotor, label.cut_mm) == (10.0, "%", 3, None)
    assert label.cut_sum_mm is None
    assert str(label) == "asymmetric:severity=10%@3"
    assert DamageLabel.from_dict(label.to_dict()) == label


@pytest.mark.parametrize(
    "text",
    [
        "",
        "broken",
        "symmetric:20@1",
        "symmetric:20:10@1",  # unequal tips are not symmetric
        "asymmetric:10:10@1",  # equal tips are not asymmetric
        "asymmetric:0:15",  # no rotor
        "asymmetric:0:15@0",
        "asymmetric:0:0@1",
        "sideways:1:2@1",
        "asymmetric:1.2.3:4@1",
    ],
)
def test_bad_labels_raise_with_the_syntax(text):
    with pytest.raises(InvalidValueError, match="expected|rotor|cut|tips|unknown"):
        DamageLabel.parse(text)


@given(
    st.sampled_from(["symmetric", "asymmetric", "longitudinal"]),
    st.integers(0, 80),
    st.integers(0, 80),
    st.integers(1, 8),
)
def test_text_and_dict_round_trip(type_, c1, c2, rotor):
    if type_ == "symmetric":
        c2 = c1
    if type_ == "asymmetric" and c1 == c2:
        c2 = c1 + 1
    if c1 + c2 == 0:
        c1 = c2 = 1 if type_ != "asymmetric" else 0
        c2 = 1
    label = DamageLabel(type_, (float(c1), float(c2)), rotor)
    assert DamageLabel.parse(str(label)) == label
    assert DamageLabel.from_dict(label.to_dict()) == label
    assert label.on_rotor(rotor + 1).rotor == rotor + 1
