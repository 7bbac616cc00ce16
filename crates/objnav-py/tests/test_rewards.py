"""The rewards alone, on data a caller's own simulator would give."""

import pytest

import objnav


def seen(obj, ty, visible=True, area=0.1, depth=2.0):
    return {"object": obj, "type": ty, "visible": visible, "box_area": area,
            "mean_box_depth": depth}


def test_binary():
    r = objnav.Reward("binary")
    r.reset()
    step = r.step("MoveAhead", "Toaster", "kitchen")
    assert step["step_penalty"] == pytest.approx(-0.01) and sum(step.values()) == pytest.approx(-0.01)
    done = r.step("Done", "Toaster", "kitchen", [seen(1, "Toaster")], success=True)
    assert done["success"] == pytest.approx(5.0) and sum(done.values()) == pytest.approx(5.0)
    with pytest.raises(ValueError, match="only possible with Done"):
        r.step("MoveAhead", "Toaster", "kitchen", success=True)


def test_depth_pays_the_target_by_distance_once():
    # r_depth for the target: R_t * k * (m * d + c) = 5 * 0.1 * (1 - 0.15 * 2) = 0.35.
    r = objnav.Reward("depth")
    r.reset()
    first = r.step("MoveAhead", "Toaster", "kitchen", [seen(3, "Toaster", depth=2.0)])
    assert first["partial_target"] == pytest.approx(0.35, abs=1e-5)
    # Farther than the best distance so far: nothing new.
    again = r.step("MoveAhead", "Toaster", "kitchen", [seen(3, "Toaster", depth=3.0)])
    assert again["partial_target"] == pytest.approx(0.0)
    r.reset()
    fresh = r.step("MoveAhead", "Toaster", "kitchen", [seen(3, "Toaster", depth=4.0)])
    assert fresh["partial_target"] == pytest.approx(5 * 0.1 * (1 - 0.15 * 4), abs=1e-5)


def test_parents_are_paid_by_the_prior():
    r = objnav.Reward("parent")
    r.reset()
    terms = r.step("MoveAhead", "Toaster", "kitchen", [seen(7, "CounterTop")])
    assert terms["partial_parents"] > 0.0
    nothing = r.step("MoveAhead", "Toaster", "kitchen", [seen(8, "Painting")])
    assert nothing["partial_parents"] == 0.0


def test_bad_sightings_are_errors():
    r = objnav.Reward("depth")
    with pytest.raises(ValueError, match="box_area 0"):
        r.step("MoveAhead", "Toaster", "kitchen", [seen(1, "Toaster", area=0.0)])
    with pytest.raises(ValueError, match="object type `Toastr`"):
        r.step("MoveAhead", "Toaster", "kitchen", [seen(1, "Toastr")])
    with pytest.raises(ValueError, match="twice"):
        r.step("MoveAhead", "Toaster", "kitchen", [seen(1, "Toaster"), seen(1, "Toaster")])
    with pytest.raises(ValueError, match="room type `garage`"):
        r.step("MoveAhead", "Toaster", "garage")
