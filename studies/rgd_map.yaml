name: rgd_map
description: >
  Target WOB against target speed for the reference string (3000 m, PI top
  drive, hook load, 7 elements) under the RGD bit law (4 blades, a = 0.108 m,
  eps = sigma = 60 MPa, zeta = 0.6, 11 mm wear flat, mu = 0.6), beside the same
  map under Tucker & Wang's law. Under RGD the bit cuts only above the contact
  force a l sigma = 71.3 kN, so the WOB axis starts at 80 kN. Each map carries its
  own law's linear stability boundary: the torque slope of Tucker & Wang's
  correlation for one, the delayed linearization (torsional analysis, the bit's
  axial motion frozen) for the other. The delay changes what drives stick-slip:
  not a torque that weakens with speed, but the depth of cut, one blade passage
  behind, whose torsional loop gain grows with the depth of cut per revolution
  (V / Omega), so the RGD boundary is a critical WOB above which steady drilling
  is torsionally unstable at every speed, and the axial mode of the delayed law
  is unstable over most of the plane.
grid:
  bit.law: [rgd, tucker_wang]
  rock.wob_kn: {linspace: [80, 200, 13]}
  top_drive.target_rpm: {linspace: [40, 200, 13]}
report:
  maps:
    - {x: top_drive.target_rpm, y: rock.wob_kn}
