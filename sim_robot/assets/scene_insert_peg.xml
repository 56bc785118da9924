<!-- Insert a held peg into a square hole (clearance 1.25 mm) inside an enclosure. The socket's height
     and its offset along the grasp axis are hidden: the task moves the `hole` body; its walls reach
     down into the table (a static body does not collide with the static table), and the enclosure is
     only a picture (no collision): the cameras see the same box whatever the socket's pose. -->
<mujoco model="insert_peg">
  <include file="common.xml"/>
  <include file="lh_hand.xml"/>
  <include file="rh_hand.xml"/>
  <asset>
    <material name="enclosure" rgba="0.45 0.45 0.5 1" reflectance="0"/>
  </asset>
  <worldbody>
    <body name="hole" pos="0.15 0 0">
      <geom name="hole_wall_yp" type="box" size="0.02625 0.01 0.065" pos="0 0.01625 -0.035" class="object" rgba="0.6 0.6 0.6 1"/>
      <geom name="hole_wall_yn" type="box" size="0.02625 0.01 0.065" pos="0 -0.01625 -0.035" class="object" rgba="0.6 0.6 0.6 1"/>
      <geom name="hole_wall_xp" type="box" size="0.01 0.00625 0.065" pos="0.01625 0 -0.035" class="object" rgba="0.6 0.6 0.6 1"/>
      <geom name="hole_wall_xn" type="box" size="0.01 0.00625 0.065" pos="-0.01625 0 -0.035" class="object" rgba="0.6 0.6 0.6 1"/>
    </body>
    <geom name="enclosure" type="box" size="0.032 0.032 0.05" pos="0.15 0 0.05" contype="0" conaffinity="0" material="enclosure"/>
    <body name="peg" pos="0.15 0 0.16">
      <freejoint name="peg"/>
      <geom name="peg" type="box" size="0.005 0.005 0.03" mass="0.05" class="object" friction="1.0 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
