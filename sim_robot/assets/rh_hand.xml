<!-- Right hand: a 6-DoF actuated wrist (x, y, z slides, roll/pitch/yaw hinges) with a thumb and an index
     finger that close along the hand's y axis. Every name carries the rh_ prefix. The hand floats under
     gravity compensation; its actuators are position servos. The finger servos are force limited, so
     the finger target beyond contact sets the grip force (about kp * overshoot, at most 25 N). -->
<mujoco>
  <default>
    <default class="rh_hand">
      <geom contype="2" conaffinity="1" condim="3" material="hand" friction="0.3 0.005 0.0001"
            solref="0.004 1" solimp="0.95 0.99 0.001"/>
      <default class="rh_pad">
        <!-- The sensing skin (sim_robot/tactile.py): a softer contact than the links, so a sliding
             pad does not chatter between contact and no contact. -->
        <geom material="pad" friction="0.3 0.005 0.0001" solref="0.008 1" solimp="0.9 0.99 0.001"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="rh_palm" pos="0.15 0 0.25" childclass="rh_hand" gravcomp="1">
      <joint name="rh_x" type="slide" axis="1 0 0" range="-0.25 0.25" damping="20"/>
      <joint name="rh_y" type="slide" axis="0 1 0" range="-0.2 0.2" damping="20"/>
      <joint name="rh_z" type="slide" axis="0 0 1" range="-0.3 0.1" damping="20"/>
      <joint name="rh_roll" type="hinge" axis="1 0 0" range="-0.8 0.8" damping="1"/>
      <joint name="rh_pitch" type="hinge" axis="0 1 0" range="-0.8 0.8" damping="1"/>
      <joint name="rh_yaw" type="hinge" axis="0 0 1" range="-0.8 0.8" damping="1"/>
      <geom name="rh_palm" type="box" size="0.025 0.07 0.01" mass="0.4"/>
      <camera name="rh_wrist" pos="0 -0.09 0.02" xyaxes="1 0 0 0 0.6 0.8" fovy="70"/>
      <body name="rh_thumb" pos="0 -0.06 -0.01" gravcomp="1">
        <joint name="rh_thumb" type="slide" axis="0 1 0" range="0 0.07" damping="2"/>
        <geom name="rh_thumb_link" type="box" size="0.008 0.004 0.035" pos="0 0 -0.035" mass="0.03"/>
        <geom name="rh_thumb_pad" class="rh_pad" type="box" size="0.01 0.002 0.01" pos="0 0.006 -0.06" mass="0.005"/>
      </body>
      <body name="rh_index" pos="0 0.06 -0.01" gravcomp="1">
        <joint name="rh_index" type="slide" axis="0 -1 0" range="0 0.07" damping="2"/>
        <geom name="rh_index_link" type="box" size="0.008 0.004 0.035" pos="0 0 -0.035" mass="0.03"/>
        <geom name="rh_index_pad" class="rh_pad" type="box" size="0.01 0.002 0.01" pos="0 -0.006 -0.06" mass="0.005"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="rh_x" joint="rh_x" kp="3000" kv="150" ctrlrange="-0.25 0.25"/>
    <position name="rh_y" joint="rh_y" kp="3000" kv="150" ctrlrange="-0.2 0.2"/>
    <position name="rh_z" joint="rh_z" kp="3000" kv="150" ctrlrange="-0.3 0.1"/>
    <position name="rh_roll" joint="rh_roll" kp="40" kv="2" ctrlrange="-0.8 0.8"/>
    <position name="rh_pitch" joint="rh_pitch" kp="40" kv="2" ctrlrange="-0.8 0.8"/>
    <position name="rh_yaw" joint="rh_yaw" kp="40" kv="2" ctrlrange="-0.8 0.8"/>
    <position name="rh_thumb" joint="rh_thumb" kp="500" kv="10" ctrlrange="0 0.07" forcerange="-25 25"/>
    <position name="rh_index" joint="rh_index" kp="500" kv="10" ctrlrange="0 0.07" forcerange="-25 25"/>
  </actuator>
</mujoco>
