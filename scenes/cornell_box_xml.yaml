# An existing Mitsuba 3 scene through lenssim's camera: the Cornell box of scenes/xml/cornell_box.xml
# (written in Mitsuba's XML, in millimetres) keeps its walls, blocks, area light and path
# integrator; match_scene_sensor takes the pose, field of view and resolution of its perspective
# sensor, which becomes an ideal pinhole (focal length from the fov and the 36 mm sensor width).
# In irradiance mode the image is the relative irradiance L·cos⁴θ (darker corners). A glass
# sphere is added from YAML, in metres like every YAML key (unit_m converts).
# Mitsuba's own render of the XML: `mitsuba scenes/xml/cornell_box.xml` (or mi.load_file).
name: cornell_box_xml
mitsuba_scene: {file: xml/cornell_box.xml, unit_m: 0.001}
render: {spp: 64, seed: 0}
camera:
  match_scene_sensor: true
  radiometry: irradiance
objects:
  - {type: sphere, center: [0.42, 0.07, 0.13], radius: 0.07,
     bsdf: {type: dielectric, int_ior: bk7, ext_ior: air}}
