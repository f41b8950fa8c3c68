# Curiosity's (MSL) front Hazcams, string A: an ESTIMATE derived from a real MER model.
# No MSL Hazcam label is in the shared data, and a search of public code and pages found no MSL FHAZ
# label's MODEL_COMPONENT values. Maki et al. 2012 ("The Mars Science Laboratory Engineering Cameras",
# Space Sci. Rev. 170: 77-93; its abstract, stored here) say MSL's engineering cameras are build-to-print
# copies of MER's (1024 x 1024 detector, Hazcams 124 deg FOV, 2.1 mrad/pixel), so the left eye is the
# real Opportunity front left Hazcam CAHVORE of `derived_from`, unchanged. Its mounting (position and
# tilt on the body) is MER1's too: an estimate, because the simulator's rover body is MER's (its wheels
# and deck are what the Hazcams see), and no MSL mounting figure was confirmed here.
instrument_host_id: MSL
instrument: FHAZ
string: A
derived_from: mer1_front_hazcam.yaml
# Maki et al. 2012 give the MSL front Hazcam stereo baseline as 16.7 cm; the stored abstract does not show
# the figure, so it is taken from the citation, not confirmed against its text.
stereo_baseline_m: 0.167
