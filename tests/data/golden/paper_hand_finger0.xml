<mujoco model="paper_hand_finger0">
  <compiler angle="radian"/>

  <option tolerance="1e-10" gravity="0 0 0" integrator="implicitfast" cone="elliptic">
    <flag refsafe="disable"/>
  </option>

  <size nkey="2"/>

  <default>
    <joint solreflimit="0.002" solimplimit="0.99 0.99"/>
    <geom condim="1" friction="0" solref="0.002" solimp="0.99 0.99"/>
    <default class="phalanx">
      <geom conaffinity="7" rgba="0.75 0.45 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <geom name="palm" size="1 1 0.005" pos="0 0 -0.015" type="box" contype="2" rgba="0.5 0.55 0.6 1"/>
    <light name="top" pos="0 0 1" type="directional"/>
    <body name="f0_base">
      <body name="f0_p0">
        <joint name="f0_j0" stiffness="0.1" range="0 2.0944" armature="1e-05" damping="0.02" axis="0 1 0" limited="true"/>
        <geom name="f0_g0" class="phalanx" size="0.005 0.0285" pos="0 0 0.0285" type="cylinder"/>
        <body name="f0_p1" pos="0 0 0.057">
          <joint name="f0_j1" stiffness="0.1" range="-0.349066 1.65806" armature="1e-05" damping="0.02" axis="0 1 0" limited="true"/>
          <geom name="f0_g1" class="phalanx" size="0.005 0.02" pos="0 0 0.02" type="cylinder"/>
          <body name="f0_p2" pos="0 0 0.04">
            <joint name="f0_j2" stiffness="0.1" range="0 1.65806" armature="1e-05" damping="0.02" axis="0 1 0" limited="true"/>
            <geom name="f0_g2" class="phalanx" size="0.005 0.014" pos="0 0 0.014" type="cylinder"/>
            <site name="f0_tip" size="0.002" pos="0 0 0.028"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="f0_tendon" springlength="0">
      <joint joint="f0_j0" coef="0.0125"/>
      <joint joint="f0_j1" coef="0.00875"/>
      <joint joint="f0_j2" coef="0.0035"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="f0_motor" tendon="f0_tendon" ctrllimited="false"/>
  </actuator>

  <keyframe>
    <key name="rest"/>
    <key name="closed" qpos="2.0944 1.65806 1.65806"/>
  </keyframe>
</mujoco>
