<?xml version="1.0" encoding="utf-8"?>
<!--
  A Cornell box in Mitsuba 3's XML, written for lenssim (after the published dimensions of the
  Cornell University Program of Computer Graphics box, simplified to a 555 mm cube with two
  rotated blocks). Scene units are millimetres: scenes/cornell_box_xml.yaml loads it with
  `mitsuba_scene: {file: xml/cornell_box.xml, unit_m: 0.001}`.
  World: x toward the red wall, y up, z into the box; the camera looks along +z.
  Rectangles are Mitsuba's [-1, 1]^2 squares with normal +z, scaled, rotated and translated;
  every wall's normal faces into the box (diffuse surfaces and the area light are one-sided).
-->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="256"/>
    <default name="max_depth" value="8"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="39.3"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="277.5, 277.5, -800" target="277.5, 277.5, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
            <boolean name="sample_border" value="false"/>
        </film>
    </sensor>

    <bsdf type="diffuse" id="white">
        <rgb name="reflectance" value="0.73, 0.73, 0.73"/>
    </bsdf>
    <bsdf type="diffuse" id="red">
        <rgb name="reflectance" value="0.63, 0.065, 0.05"/>
    </bsdf>
    <bsdf type="diffuse" id="green">
        <rgb name="reflectance" value="0.14, 0.45, 0.091"/>
    </bsdf>

    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <scale value="277.5"/>
            <rotate x="1" angle="-90"/>
            <translate x="277.5" y="0" z="277.5"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="ceiling">
        <transform name="to_world">
            <scale value="277.5"/>
            <rotate x="1" angle="90"/>
            <translate x="277.5" y="555" z="277.5"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="back_wall">
        <transform name="to_world">
            <scale value="277.5"/>
            <rotate y="1" angle="180"/>
            <translate x="277.5" y="277.5" z="555"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="red_wall">
        <transform name="to_world">
            <scale value="277.5"/>
            <rotate y="1" angle="-90"/>
            <translate x="555" y="277.5" z="277.5"/>
        </transform>
        <ref id="red"/>
    </shape>
    <shape type="rectangle" id="green_wall">
        <transform name="to_world">
            <scale value="277.5"/>
            <rotate y="1" angle="90"/>
            <translate x="0" y="277.5" z="277.5"/>
        </transform>
        <ref id="green"/>
    </shape>

    <shape type="cube" id="short_block">
        <transform name="to_world">
            <scale value="82.5"/>
            <rotate y="1" angle="-17"/>
            <translate x="185" y="82.5" z="170"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="cube" id="tall_block">
        <transform name="to_world">
            <scale x="82.5" y="165" z="82.5"/>
            <rotate y="1" angle="17"/>
            <translate x="370" y="165" z="350"/>
        </transform>
        <ref id="white"/>
    </shape>

    <shape type="rectangle" id="light">
        <transform name="to_world">
            <scale x="65" y="52.5" z="1"/>
            <rotate x="1" angle="90"/>
            <translate x="277.5" y="554" z="277.5"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="17, 12, 4"/>
        </emitter>
    </shape>
</scene>
