<!-- Polish a long standing board with the right index pad. The task sets the board's friction during
     the episode (the polish sets at a hidden moment) and moves it across (its easel sways); nothing of
     the friction shows to the cameras: the board is one plain box whose ends lie outside the wrist
     camera's view wherever the stroke runs. -->
<mujoco model="wipe_board">
  <include file="common.xml"/>
  <include file="lh_hand.xml"/>
  <include file="rh_hand.xml"/>
  <worldbody>
    <body name="board" pos="0.15 0.001 0.04">
      <!-- priority 1: the board's friction alone acts (not the larger of it and the pad's), with the
           pad's own contact softness, so a pad pressed lightly on the fresh polish slides smoothly. -->
      <geom name="board" type="box" size="0.3 0.005 0.04" class="object" rgba="0.95 0.95 0.95 1"
            friction="0.1 0.005 0.0001" priority="1" solref="0.008 1" solimp="0.9 0.99 0.001"/>
    </body>
  </worldbody>
</mujoco>
