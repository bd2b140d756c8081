"""The paper's reported numbers, in SI units, each with the place it is stated.

This is the only module of `analysis` that holds numbers taken from the paper
(Leszczynski et al., "Modeling the transition between stable and unstable
operation while emptying a silo"); everything else compares against it.
"""
from dataclasses import dataclass

G = 9.81  # m/s^2, gravity (the value that reproduces Table 1's gamma column)

# --- Fig. 1: silo geometry -------------------------------------------------------
B_OUTLET_M = 0.0425      # Fig. 1 H11 = H21; Sect. 2 "square outlet b_si = 4.25 cm"
W_SECTION_M = 0.073      # Fig. 1 H12 = H22, width of the vertical section
H31_M = 0.299            # Fig. 1 H31
H32_M = 0.399            # Fig. 1 H32 (total height); H32 - H31 = 0.1 m hopper
H_SI_M = 0.139           # Sect. 2: height from the hopper apex to the outlet

# --- Sect. 2: experiment and DEM of the two extreme cases ------------------------
H_BED_EXP_DRY_M = 0.21          # Sect. 2 / Fig. 3a, experiment, dry
H_BED_EXP_WET_M = 0.23          # Sect. 2 / Fig. 3b, experiment, wet
H_BED_DEM_DRY_M = 0.215         # Sect. 2 (before Fig. 6), paper's DEM, dry
H_BED_DEM_WET_M = 0.225         # Sect. 2 (before Fig. 6), paper's DEM, wet
T_D_EXP_S = 0.88                # Sect. 2 / Fig. 6, experiment, dry
T_D_EXP_ERR_S = 0.04            # Sect. 2, camera accuracy
T_D_DEM_S = 0.86                # Sect. 2 / Fig. 6, paper's DEM, dry (+- 0.04 s)
DT_DEM_S = 2e-5                 # Sect. 2, DEM time step
N_PARTICLES = 3000              # Sect. 2

# --- Sect. 4 / Fig. 7: total emptying time T per c* --------------------------------
T_TOTAL_S = {0.0: 0.88, 0.1: 25.34, 0.25: 31.31, 1.0: 50.00}   # Sect. 4, text below Fig. 7
FIG7_CSTARS = (0.0, 0.1, 0.25, 1.0)                           # Fig. 7a-d

# --- Sect. 4 / Fig. 8: fitted parameters --------------------------------------------
ALPHA_DRY = 0.99          # Sect. 4, Fig. 7a, c* = 0
LAM_DRY = 5.0             # Sect. 4, Fig. 7a, c* = 0 ("lambda = 5 1/5", read as 5 1/s)
ALPHA_BLOCKED = 0.60      # Sect. 4, Fig. 8a, "when alpha reaches 0.60 ... blocking"
CSTAR_LAMBDA_JUMP = 0.5   # Sect. 4, Fig. 8b, "sharp jump of lambda for c* = 0.5"

# --- Sect. 2, Fig. 2: shear tests ---------------------------------------------------
C_NATURAL_PA = 5.5e3      # Sect. 2, 11.06 % moisture, cohesion
PHI_NATURAL_DEG = 42.7    # Sect. 2
C_MAX_PA = 10.6e3         # Sect. 2, 27.40 % moisture, c_max
PHI_WET_DEG = 39.1        # Sect. 2


@dataclass(frozen=True)
class Table1Row:
    """One row of the paper's Table 1 (stresses at the outlet b_si), SI units."""
    material: str
    moisture_pct: float
    phi_deg: float        # internal friction angle
    delta_deg: float      # effective angle of internal friction
    phi_w_deg: float      # wall friction angle
    rho_b: float          # bulk density, kg/m^3
    gamma: float          # bulk unit weight, N/m^3 (printed as "kJ/m^3", i.e. kN/m^3)
    sigma_1: float        # major principal stress at the outlet, Pa
    sigma_cs: float       # "compressive stress in the arch", Pa
    sigma_cp: float       # "uniaxial compressive yield stress", Pa


TABLE1 = (  # Table 1, Sect. 2
    Table1Row("dry", 0.0, 43.00, 43.00, 21.0, 741.5, 7.27e3, 461.0, 312.0, 0.0),
    Table1Row("natural wet", 11.06, 42.70, 44.29, 21.0, 851.6, 8.35e3, 520.0, 358.0, 271.0),
    Table1Row("wet", 27.40, 39.10, 42.37, 18.0, 1015.0, 9.96e3, 690.0, 427.0, 484.0),
)

B_CRIT_M = {11.06: 0.0248, 27.40: 0.0590}   # Sect. 2 / Fig. 4: critical outlet size


def table1_row(material):
    """The Table 1 row named `material` ("dry", "natural wet" or "wet")."""
    for row in TABLE1:
        if row.material == material:
            return row
    raise ValueError(f"material={material!r}: allowed {[r.material for r in TABLE1]}")
