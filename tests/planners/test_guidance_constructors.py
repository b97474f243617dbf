"""The registered guidance controllers share DDPGuidance's one constructor."""

from __future__ import annotations

import inspect

import pytest

from planners.guidance import DDPGuidance, EulerDDPGuidance, VIDDPGuidance
from slung_env.controllers import available_controllers, make_controller

KEYWORDS = ["horizon", "dt", "alpha", "weights", "ddp", "wind_model", "command_limits", "limits",
            "command_lead", "load_allowance"]  # fmt: skip


@pytest.mark.parametrize(
    ("name", "cls", "discretization"),
    [("vi-ddp", VIDDPGuidance, "vi"), ("euler-ddp", EulerDDPGuidance, "euler")],
)
def test_registered_guidance_keeps_its_name_and_keywords(name, cls, discretization):
    assert available_controllers()[name].load() is cls
    assert cls.name == name
    parameters = inspect.signature(cls).parameters
    assert list(parameters) == KEYWORDS
    assert all(p.kind is p.KEYWORD_ONLY for p in parameters.values())
    guidance = make_controller(name, horizon=6.0, dt=0.2)
    assert type(guidance) is cls and guidance.name == name
    assert guidance.discretization == discretization
    assert (guidance.horizon, guidance.dt, guidance.knots) == (6.0, 0.2, 30)
    with pytest.raises(ValueError, match=f"discretization: not an option of controller '{name}'"):
        make_controller(name, discretization="vi")
    with pytest.raises(TypeError):
        cls("vi")  # the discretization is the class's


def test_the_base_class_names_no_controller():
    assert "name" not in vars(DDPGuidance)
    assert not hasattr(DDPGuidance, "name")
    assert list(inspect.signature(DDPGuidance).parameters) == ["discretization", *KEYWORDS]
    assert DDPGuidance("euler", dt=0.2).discretization == "euler"


def test_euler_refuses_a_quadrature_point():
    # the shared signature lists alpha, but only the VI has one: Euler must not ignore it
    with pytest.raises(ValueError, match="alpha: the Euler discretization has none"):
        make_controller("euler-ddp", alpha=0.3)
    assert make_controller("vi-ddp", alpha=0.3).alpha == 0.3
