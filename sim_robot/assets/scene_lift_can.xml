<!-- Lift a can with the right hand. Mass and friction are set per episode by the task. -->
<mujoco model="lift_can">
  <include file="common.xml"/>
  <include file="lh_hand.xml"/>
  <include file="rh_hand.xml"/>
  <worldbody>
    <body name="can" pos="0.15 0 0.05">
      <freejoint name="can"/>
      <geom name="can" type="cylinder" size="0.03 0.05" mass="0.3" class="object" friction="0.8 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
