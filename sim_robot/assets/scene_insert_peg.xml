<!-- Insert a held peg into a square hole (clearance 0.75 mm). The hole's true offset is hidden. -->
<mujoco model="insert_peg">
  <include file="common.xml"/>
  <include file="lh_hand.xml"/>
  <include file="rh_hand.xml"/>
  <worldbody>
    <body name="hole" pos="0.15 0 0">
      <geom name="hole_wall_yp" type="box" size="0.02575 0.01 0.015" pos="0 0.01575 0.015" class="object" rgba="0.6 0.6 0.6 1"/>
      <geom name="hole_wall_yn" type="box" size="0.02575 0.01 0.015" pos="0 -0.01575 0.015" class="object" rgba="0.6 0.6 0.6 1"/>
      <geom name="hole_wall_xp" type="box" size="0.01 0.00575 0.015" pos="0.01575 0 0.015" class="object" rgba="0.6 0.6 0.6 1"/>
      <geom name="hole_wall_xn" type="box" size="0.01 0.00575 0.015" pos="-0.01575 0 0.015" class="object" rgba="0.6 0.6 0.6 1"/>
    </body>
    <body name="peg" pos="0.15 0 0.075">
      <freejoint name="peg"/>
      <geom name="peg" type="box" size="0.005 0.005 0.03" mass="0.05" class="object" friction="1.0 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
