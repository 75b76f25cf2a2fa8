<mujoco model="cody scene">
  <!--
    The arena of thesis 5-1: a 3 m x 3 m square (border lines only, no walls, so the MuJoCo
    plant meets nothing that the ideal unicycle does not), and the five goal poses (5-1)
    as purely visual arrows pointing along the goal heading.
  -->
  <include file="cody.xml"/>

  <!-- Free-camera framing: look at the arena centre, extent 1.5 m (half the arena side). -->
  <statistic center="0 0 0.1" extent="1.5"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <!-- Default free-camera view angles (degrees, as MuJoCo always takes them here). -->
    <global azimuth="120" elevation="-25" offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <!--
      Checker floor, texrepeat 4 with texuniform: 0.25 m squares (12 across the 3 m arena in
      the rendered cody.png), so the goals at +-0.5 m sit on square corners.
    -->
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="4 4" reflectance="0.2"/>
    <material name="tape" rgba="0.95 0.95 0.2 1"/>
    <material name="goal" rgba="0.1 0.4 1 1"/>
    <!--
      Arrow head: a flat triangular prism, 0.04 m long, 0.05 m wide, 0.004 m thick, tip on +x.
    -->
    <mesh name="arrow_head" vertex="0.04 0 0  0 0.025 0  0 -0.025 0  0.04 0 0.004  0 0.025 0.004  0 -0.025 0.004"/>
  </asset>

  <default>
    <default class="marker">
      <!-- Visual only: no collisions, no mass; group 2 like the robot's visual geoms. -->
      <geom contype="0" conaffinity="0" group="2" density="0" material="goal"/>
    </default>
    <default class="tape">
      <geom contype="0" conaffinity="0" group="2" density="0" material="tape" type="box"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <!--
      Floor. Priority 1 (above the tires' 0, below the casters' 2): the tire-floor contact
      takes the floor's friction, so this one number is the wheel-floor friction (rubber
      bands on a lab floor, assumed 0.8) and the plant key floor_friction can lower it.
      Size 0 0 0.05: an infinite plane, grid spacing 0.05 m in the renderer.
    -->
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane" friction="0.8 0.005 0.0001"
      priority="1" condim="3"/>

    <!-- Arena border: 0.05 m wide tape (half-size 0.025), 1 mm thick, centred on x, y = +-1.5 m. -->
    <geom name="border_north" class="tape" size="1.525 0.025 0.001" pos="0 1.5 0.001"/>
    <geom name="border_south" class="tape" size="1.525 0.025 0.001" pos="0 -1.5 0.001"/>
    <geom name="border_east" class="tape" size="0.025 1.525 0.001" pos="1.5 0 0.001"/>
    <geom name="border_west" class="tape" size="0.025 1.525 0.001" pos="-1.5 0 0.001"/>

    <!--
      Goals of thesis (5-1), global (x, y, theta): a disc (radius 0.04 m, 1 mm thick) at the
      goal position, a shaft 0.1 m along the heading and an arrow head at its tip.
      pi = 3.14159265, pi/2 = 1.57079633.
    -->
    <!-- z1 = (-0.5, -0.5, pi) -->
    <geom name="goal_1_disc" class="marker" type="cylinder" size="0.04 0.001" pos="-0.5 -0.5 0.002"/>
    <geom name="goal_1_shaft" class="marker" type="capsule" size="0.006" fromto="-0.5 -0.5 0.004 -0.6 -0.5 0.004"/>
    <geom name="goal_1_head" class="marker" type="mesh" mesh="arrow_head" pos="-0.6 -0.5 0.002" euler="0 0 3.14159265"/>
    <!-- z2 = (0.5, 0.5, 0) -->
    <geom name="goal_2_disc" class="marker" type="cylinder" size="0.04 0.001" pos="0.5 0.5 0.002"/>
    <geom name="goal_2_shaft" class="marker" type="capsule" size="0.006" fromto="0.5 0.5 0.004 0.6 0.5 0.004"/>
    <geom name="goal_2_head" class="marker" type="mesh" mesh="arrow_head" pos="0.6 0.5 0.002" euler="0 0 0"/>
    <!-- z3 = (0.5, -0.5, pi/2) -->
    <geom name="goal_3_disc" class="marker" type="cylinder" size="0.04 0.001" pos="0.5 -0.5 0.002"/>
    <geom name="goal_3_shaft" class="marker" type="capsule" size="0.006" fromto="0.5 -0.5 0.004 0.5 -0.4 0.004"/>
    <geom name="goal_3_head" class="marker" type="mesh" mesh="arrow_head" pos="0.5 -0.4 0.002" euler="0 0 1.57079633"/>
    <!-- z4 = (-0.5, 0.5, -pi/2) -->
    <geom name="goal_4_disc" class="marker" type="cylinder" size="0.04 0.001" pos="-0.5 0.5 0.002"/>
    <geom name="goal_4_shaft" class="marker" type="capsule" size="0.006" fromto="-0.5 0.5 0.004 -0.5 0.4 0.004"/>
    <geom name="goal_4_head" class="marker" type="mesh" mesh="arrow_head" pos="-0.5 0.4 0.002" euler="0 0 -1.57079633"/>
    <!-- z5 = (0, 0, 0), the start pose -->
    <geom name="goal_5_disc" class="marker" type="cylinder" size="0.04 0.001" pos="0 0 0.002"/>
    <geom name="goal_5_shaft" class="marker" type="capsule" size="0.006" fromto="0 0 0.004 0.1 0 0.004"/>
    <geom name="goal_5_head" class="marker" type="mesh" mesh="arrow_head" pos="0.1 0 0.002" euler="0 0 0"/>

    <!--
      Overview camera 3.0 m south of and 3.6 m above the centre, looking at it (view axis
      (0, 3.0, -3.6) normalised, so y axis (0, 0.768, 0.640)): the whole arena in view.
    -->
    <camera name="overview" pos="0 -3.0 3.6" xyaxes="1 0 0 0 0.768 0.640"/>
    <!-- Close-up camera that keeps the chassis in view from 0.45 m off, 0.35 m up. -->
    <camera name="closeup" mode="targetbody" target="chassis" pos="0.45 -0.45 0.35"/>
  </worldbody>
</mujoco>
