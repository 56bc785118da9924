<!-- Shared physics options, table, lights and cameras. Included by every scene. -->
<mujoco>
  <!-- 600 Hz physics; elliptic cone + impratio 10 keeps a pinch from creeping (DESIGN.md section 8). -->
  <option timestep="0.0016666667" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <visual>
    <global offwidth="256" offheight="256"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.5 0.5 0.5" diffuse="0.4 0.4 0.4" specular="0 0 0"/>
  </visual>
  <asset>
    <material name="table" rgba="0.55 0.45 0.35 1" reflectance="0"/>
    <material name="hand" rgba="0.25 0.25 0.28 1" reflectance="0"/>
    <material name="pad" rgba="0.9 0.6 0.2 1" reflectance="0"/>
    <material name="object" rgba="0.2 0.5 0.8 1" reflectance="0"/>
  </asset>
  <default>
    <default class="object">
      <!-- Objects and the table collide with hands (contype 2) and with each other. -->
      <geom contype="1" conaffinity="3" condim="3" material="object"
            solref="0.004 1" solimp="0.95 0.99 0.001"/>
    </default>
  </default>
  <worldbody>
    <geom name="table" type="box" size="0.5 0.4 0.02" pos="0 0 -0.02" class="object" material="table"/>
    <camera name="top" pos="0 -0.35 0.75" xyaxes="1 0 0 0 0.9 0.44" fovy="50"/>
  </worldbody>
</mujoco>
