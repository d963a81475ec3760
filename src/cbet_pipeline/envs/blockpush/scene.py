"""The MJCF scene of the multimodal block-push table (after IBC's block-push environment).

Kept as a template string so the offscreen buffer always matches the requested camera
size: a larger buffer than the image costs render time on the CPU.
"""

from __future__ import annotations

BLOCK_HALF_SIZE = 0.025  # blocks are 5 cm cubes
PUSHER_RADIUS = 0.015
TARGET_HALF_SIZE = 0.05  # drawn square; "in target" is a 0.05 radius around its centre

BLOCK_COLORS = ("0.85 0.15 0.15 1", "0.15 0.7 0.2 1")  # block0 red, block1 green
TARGET_COLORS = ("0.95 0.55 0.55 1", "0.55 0.9 0.6 1")

_TEMPLATE = """
<mujoco model="blockpush_multimodal">
  <compiler angle="radian"/>
  <option timestep="{timestep}" integrator="implicitfast"/>
  <visual>
    <global offwidth="{width}" offheight="{height}"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
  </visual>
  <default>
    <geom contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <geom name="table" type="plane" size="0.45 0.55 0.01" pos="0.4 -0.05 0" rgba="0.82 0.8 0.74 1"/>
    <body name="target0" mocap="true" pos="0.3 0.2 0.001">
      <geom name="target0" type="box" size="{target} {target} 0.0008" rgba="{target_color0}"/>
    </body>
    <body name="target1" mocap="true" pos="0.5 0.2 0.001">
      <geom name="target1" type="box" size="{target} {target} 0.0008" rgba="{target_color1}"/>
    </body>
    {blocks}
    <body name="pusher" pos="0 0 0.035">
      <joint name="pusher_x" type="slide" axis="1 0 0" damping="2"/>
      <joint name="pusher_y" type="slide" axis="0 1 0" damping="2"/>
      <geom name="pusher" type="cylinder" size="{pusher} 0.035" mass="1.0" rgba="0.25 0.3 0.85 1"
            contype="1" conaffinity="1" friction="0.3 0.005 0.0001"/>
    </body>
    <!-- overhead: 0.81 m across the table, 8.4 mm per pixel at 96 px. Framed tighter on the
         blocks' and targets' region (pos 0.4 0.015 1.05, fovy 30: 0.56 m) the encoders placed
         the blocks no better (docs/visual-ablation.md, item 3), so the wider view stays. -->
    <camera name="overhead" pos="0.4 -0.02 1.05" xyaxes="1 0 0 0 1 0" fovy="42"/>
    <camera name="front" pos="0.4 -0.95 0.62" xyaxes="1 0 0 0 0.55 0.835" fovy="45"/>
  </worldbody>
  <actuator>
    <position name="pusher_x" joint="pusher_x" kp="2000" kv="90" ctrllimited="false"/>
    <position name="pusher_y" joint="pusher_y" kp="2000" kv="90" ctrllimited="false"/>
  </actuator>
</mujoco>
"""

_BLOCK = """
    <body name="block{i}" pos="0 0 {half}">
      <joint name="block{i}_x" type="slide" axis="1 0 0" damping="6" frictionloss="0.15" armature="0.01"/>
      <joint name="block{i}_y" type="slide" axis="0 1 0" damping="6" frictionloss="0.15" armature="0.01"/>
      <joint name="block{i}_yaw" type="hinge" axis="0 0 1" damping="0.004" frictionloss="0.0005" armature="0.0002"/>
      <geom name="block{i}" type="box" size="{half} {half} {half}" mass="0.1" rgba="{color}"
            contype="1" conaffinity="1" friction="0.3 0.005 0.0001"/>
    </body>"""


def scene_xml(width: int = 96, height: int = 96, timestep: float = 0.005) -> str:
    """The scene with an offscreen buffer of exactly `width` x `height`."""
    blocks = "".join(_BLOCK.format(i=i, half=BLOCK_HALF_SIZE, color=BLOCK_COLORS[i]) for i in range(2))
    return _TEMPLATE.format(
        width=width,
        height=height,
        timestep=timestep,
        target=TARGET_HALF_SIZE,
        target_color0=TARGET_COLORS[0],
        target_color1=TARGET_COLORS[1],
        pusher=PUSHER_RADIUS,
        blocks=blocks,
    )
