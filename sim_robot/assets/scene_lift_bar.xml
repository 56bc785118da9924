<!-- Lift a long bar with both hands. Mass, friction and the centre of mass along the bar are hidden. -->
<mujoco model="lift_bar">
  <include file="common.xml"/>
  <include file="lh_hand.xml"/>
  <include file="rh_hand.xml"/>
  <worldbody>
    <body name="bar" pos="0 0 0.02" simple="false">
      <freejoint name="bar"/>
      <geom name="bar" type="box" size="0.18 0.015 0.02" mass="0.5" class="object" friction="0.8 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
