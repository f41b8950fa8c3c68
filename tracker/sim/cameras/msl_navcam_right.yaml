# Curiosity's (MSL) right Navcam, string B, as its downlinked label carries it.
# Source: GEOMETRIC_CAMERA_MODEL_PARMS of the real RDR NRB_701384494RAD_F0933408NCAM00200M1.LBL (sol 3423,
# ../shared/data/realworld/, CALIBRATION_SOURCE_ID 7), copied digit for digit: CAHVOR, ROVER_NAV_FRAME
# (+X forward, +Y right, +Z down, origin between the middle wheels on their axle), full 1024 x 1024 frame
# (PIXEL_AVERAGING 1 x 1, FIRST_LINE(_SAMPLE) 1). Its RSM_HEAD_FRAME group (the mast head in
# ROVER_NAV_FRAME at that image) is kept with it: the pair is rendered at that pointing.
# tests/sim/test_msl_render.py holds these values against that label.
instrument_host_id: MSL
instrument: NAV
string: B
source_product: NRB_701384494RAD_F0933408NCAM00200M1.LBL
right:
  type: CAHVOR
  frame: rover
  width_px: 1024
  height_px: 1024
  C: [0.953081, 0.73726, -1.83989]
  A: [0.618021, -0.158337, 0.77004]
  H: [622.104, 1100.34, 388.488]
  V: [-588.847, 157.012, 1176.62]
  O: [0.615121, -0.158216, 0.772384]
  R: [1.33978e-05, 0.00183708, -0.0057961]
rsm_head_frame:
  origin_offset_m: [0.804365, 0.559458, -1.90608]
  rotation_quaternion_sxyz: [0.898959, -0.0519561, -0.419437, -0.115093]
# Only the right eye's label is at hand: the left eye is the right one moved against the right model's
# image x axis (-Hx) by the stereo baseline, the two eyes parallel (no toe-in: an estimate, none published
# was found here). Maki et al. 2012 ("The Mars Science Laboratory Engineering Cameras", Space Sci. Rev.
# 170: 77-93) give the Navcam stereo baseline as 42.4 cm; the stored abstract of that paper does not show
# the figure (it gives 45 deg FOV, 0.82 mrad/pixel), so 42.4 cm is taken from the citation. The C vectors
# of a real sol-542 Navcam B pair are 0.423 m apart (../shared/data/realworld/README.md).
stereo_baseline_m: 0.424
