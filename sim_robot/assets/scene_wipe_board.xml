<!-- Wipe a standing board with the right index pad. Its exact position and tilt are hidden. -->
<mujoco model="wipe_board">
  <include file="common.xml"/>
  <include file="lh_hand.xml"/>
  <include file="rh_hand.xml"/>
  <worldbody>
    <body name="board" pos="0.15 0.001 0.04">
      <geom name="board" type="box" size="0.1 0.005 0.04" class="object" rgba="0.95 0.95 0.95 1"
            friction="0.3 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
