# Perseverance's (Mars 2020) front Hazcams: an ESTIMATE derived from a real MER model.
# No M2020 Hazcam record is in the shared data, and a search of public code and pages found no M2020 FHAZ
# record's camera_model_component_list. The left eye is the real Opportunity front left Hazcam CAHVORE of
# `derived_from`, its image plane scaled about the principal point to the M2020 detector (5120 x 3840,
# the principal point at its centre) by the ratio of the two cameras' pixel scales:
#   MER Hazcam 2.1 mrad/pixel (Maki et al. 2003, JGR 108(E12) 8071, abstract, stored here),
#   M2020 Hazcam 0.46 mrad/pixel at full resolution (Maki et al. 2020, Space Sci. Rev. 216:137; taken from
#   the citation, its stored excerpt does not show the figure).
# The scaled model spans 124 deg over 1024 x 4.57 = 4675 px, so the 5120 px detector sees about 136 deg,
# the FOV Maki et al. 2020 give. The fish-eye distortion (O, R, E, MTYPE, MPARM) is MER's: an estimate.
# Mounting (position and tilt) is MER1's: the simulator's rover body is MER's, and no M2020 mounting figure
# was confirmed here.
instrument_host_id: M2020
instrument: FRONT_HAZCAM
derived_from: mer1_front_hazcam.yaml
detector_width_px: 5120
detector_height_px: 3840
source_mrad_per_px: 2.1
mrad_per_px: 0.46
# Maki et al. 2020 give the Perseverance front Hazcam stereo baseline as 24.8 cm (from the citation, not
# confirmed against its text).
stereo_baseline_m: 0.248
# The rendered products: the full detector binned 4 x 4 on board (subframe_rect 1, 1, 5120, 3840;
# scale_factor 4 -> 1280 x 960 px), as the Navcam pair. The Hazcams are body-mounted: the record's mast
# pointing is where the RSM stands (straight ahead, level: an estimate, it only places the mast's shadow).
scale_factor: 4
mast_az_deg: 0.0
mast_el_deg: 0.0
