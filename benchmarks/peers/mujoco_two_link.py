"""The paper's two-link arm in MJCF, the MuJoCo benchmark peer (benchmark-only: needs ``mujoco``).

Same arm as ``twolink_pin.model.urdf_template``: two hinges about ``-y`` in the x-z plane,
uniform rods
(mass ``m``, centre of mass at ``l/2``, inertia ``m l^2 / 12`` about the two axes normal to the
rod; the rod's own axis gets a negligible 1e-9 kg m^2, which planar motion never excites), an
optional point payload at the tip, viscous joint damping, contacts and constraints disabled,
and one unlimited motor per joint (``gear = 1``: the control is the joint torque [N m]).
MuJoCo's RK4 holds the control over each step, as ``twolink_pin.simulate`` does.

``python benchmarks/peers/mujoco_two_link.py > benchmarks/peers/two_link.xml`` regenerates the
paper arm's file.
"""

from __future__ import annotations

_BODY = """\
{indent}<body name="{name}" pos="{x:.17g} 0 0">
{indent}  <joint name="{joint}" type="hinge" axis="0 -1 0" damping="{damping:.17g}"/>
{indent}  <inertial pos="{half:.17g} 0 0" mass="{mass:.17g}"
{indent}            diaginertia="1e-9 {inertia:.17g} {inertia:.17g}"/>
{indent}  <geom type="capsule" fromto="0 0 0 {length:.17g} 0 0" size="0.02" rgba="{rgba}"/>
"""


def render_mjcf(
    m1: float = 1.0,
    m2: float = 1.0,
    l1: float = 0.3,
    l2: float = 0.3,
    g: float = 9.8,
    payload: float = 0.0,
    damping: tuple[float, float] = (0.0, 0.0),
    dt: float = 1e-3,
) -> str:
    """The MJCF text of the arm (parameters as ``Arm.from_params``; ``dt`` the RK4 step [s])."""
    link1 = _BODY.format(
        indent="    ", name="link1", x=0.0, joint="joint1", damping=damping[0], half=l1 / 2,
        mass=m1, inertia=m1 * l1**2 / 12, length=l1, rgba="0.12 0.47 0.71 1",
    )  # fmt: skip
    link2 = _BODY.format(
        indent="      ", name="link2", x=l1, joint="joint2", damping=damping[1], half=l2 / 2,
        mass=m2, inertia=m2 * l2**2 / 12, length=l2, rgba="1 0.5 0.05 1",
    )  # fmt: skip
    tip = ""
    if payload > 0:
        tip = (
            f'        <body name="tip" pos="{l2:.17g} 0 0">\n'
            f'          <inertial pos="0 0 0" mass="{payload:.17g}"'
            ' diaginertia="1e-9 1e-9 1e-9"/>\n'
            "        </body>\n"
        )
    return (
        '<mujoco model="two_link">\n'
        '  <compiler angle="radian" inertiafromgeom="false"/>\n'
        f'  <option timestep="{dt:.17g}" integrator="RK4" gravity="0 0 {-g:.17g}">\n'
        '    <flag contact="disable" constraint="disable"/>\n'
        "  </option>\n"
        '  <default><geom contype="0" conaffinity="0"/></default>\n'
        "  <worldbody>\n" + link1 + link2 + tip + "      </body>\n    </body>\n"
        "  </worldbody>\n"
        "  <actuator>\n"
        '    <motor joint="joint1" gear="1"/>\n'
        '    <motor joint="joint2" gear="1"/>\n'
        "  </actuator>\n"
        "</mujoco>\n"
    )


if __name__ == "__main__":  # pragma: no cover
    print(render_mjcf(), end="")
