<!-- Left hand: a 6-DoF actuated wrist (x, y, z slides, roll/pitch/yaw hinges) with a thumb and an index
     finger that close along the hand's y axis. Every name carries the lh_ prefix. The hand floats under
     gravity compensation; its actuators are position servos. The finger servos are force limited, so
     the finger target beyond contact sets the grip force (about kp * overshoot, at most 25 N). -->
<mujoco>
  <default>
    <default class="lh_hand">
      <geom contype="2" conaffinity="1" condim="3" material="hand" friction="0.3 0.005 0.0001"
            solref="0.004 1" solimp="0.95 0.99 0.001"/>
      <default class="lh_pad">
        <!-- The sensing skin (sim_robot/tactile.py): a softer contact than the links, so a sliding
             pad does not chatter between contact and no contact. -->
        <geom material="pad" friction="0.3 0.005 0.0001" solref="0.008 1" solimp="0.9 0.99 0.001"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="lh_palm" pos="-0.15 0 0.25" childclass="lh_hand" gravcomp="1">
      <joint name="lh_x" type="slide" axis="1 0 0" range="-0.25 0.25" damping="20"/>
      <joint name="lh_y" type="slide" axis="0 1 0" range="-0.2 0.2" damping="20"/>
      <joint name="lh_z" type="slide" axis="0 0 1" range="-0.3 0.1" damping="20"/>
      <joint name="lh_roll" type="hinge" axis="1 0 0" range="-0.8 0.8" damping="1"/>
      <joint name="lh_pitch" type="hinge" axis="0 1 0" range="-0.8 0.8" damping="1"/>
      <joint name="lh_yaw" type="hinge" axis="0 0 1" range="-0.8 0.8" damping="1"/>
      <geom name="lh_palm" type="box" size="0.025 0.07 0.01" mass="0.4"/>
      <camera name="lh_wrist" pos="0 -0.09 0.02" xyaxes="1 0 0 0 0.6 0.8" fovy="70"/>
      <body name="lh_thumb" pos="0 -0.06 -0.01" gravcomp="1">
        <joint name="lh_thumb" type="slide" axis="0 1 0" range="0 0.07" damping="2"/>
        <geom name="lh_thumb_link" type="box" size="0.008 0.004 0.035" pos="0 0 -0.035" mass="0.03"/>
        <geom name="lh_thumb_pad" class="lh_pad" type="box" size="0.01 0.002 0.01" pos="0 0.006 -0.06" mass="0.005"/>
      </body>
      <body name="lh_index" pos="0 0.06 -0.01" gravcomp="1">
        <joint name="lh_index" type="slide" axis="0 -1 0" range="0 0.07" damping="2"/>
        <geom name="lh_index_link" type="box" size="0.008 0.004 0.035" pos="0 0 -0.035" mass="0.03"/>
        <geom name="lh_index_pad" class="lh_pad" type="box" size="0.01 0.002 0.01" pos="0 -0.006 -0.06" mass="0.005"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="lh_x" joint="lh_x" kp="3000" kv="150" ctrlrange="-0.25 0.25"/>
    <position name="lh_y" joint="lh_y" kp="3000" kv="150" ctrlrange="-0.2 0.2"/>
    <position name="lh_z" joint="lh_z" kp="3000" kv="150" ctrlrange="-0.3 0.1"/>
    <position name="lh_roll" joint="lh_roll" kp="40" kv="2" ctrlrange="-0.8 0.8"/>
    <position name="lh_pitch" joint="lh_pitch" kp="40" kv="2" ctrlrange="-0.8 0.8"/>
    <position name="lh_yaw" joint="lh_yaw" kp="40" kv="2" ctrlrange="-0.8 0.8"/>
    <position name="lh_thumb" joint="lh_thumb" kp="500" kv="10" ctrlrange="0 0.07" forcerange="-25 25"/>
    <position name="lh_index" joint="lh_index" kp="500" kv="10" ctrlrange="0 0.07" forcerange="-25 25"/>
  </actuator>
</mujoco>
