//! DOPRI5: Dormand & Prince, "A family of embedded Runge–Kutta formulae",
//! J. Comput. Appl. Math. 6 (1980) 19–26; order 5 with embedded order 4, FSAL.
//! Dense output of order 4: the continuous extension of Hairer's DOPRI5 code
//! (Hairer, Nørsett & Wanner, Solving ODEs I, II.6, coefficients d_i due to
//! Shampine), rewritten here as polynomials `b_i(θ)` (exact rationals expanded
//! with Python's `fractions`, then rounded).

use super::tableau::ErkTableau;

/// The DOPRI5 tableau.
pub static DOPRI5: ErkTableau = ErkTableau {
    name: "dopri5",
    reference: "Dormand & Prince, JCAM 6 (1980); dense output: Hairer, Norsett & Wanner I, II.6",
    order: 5,
    embedded_order: 4,
    dense_order: 4,
    a: &[
        &[],
        &[1.0 / 5.0],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0],
        &[9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0],
        &[35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
    ],
    b: &[35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0],
    e: &[71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0],
    c: &[0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    fsal: true,
    stability_boundary: 3.306567892634946,
    stiffness_threshold: 3.25,
    dense: &[
        &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        &[
            -2.8535800653862835,
            0.0,
            4.023133379230305,
            -3.7324019615885042,
            2.5548038301849423,
            -1.3744241142186024,
            1.3824689317781436,
        ],
        &[
            3.0717434641059005,
            0.0,
            -6.249321565289,
            10.068970589843675,
            -6.399112377351017,
            3.272657752246729,
            -3.764937863556287,
        ],
        &[
            -1.1270175653862835,
            0.0,
            2.675424484351598,
            -5.685526961588504,
            3.5219323679207912,
            -1.7672812570757455,
            2.382468931778144,
        ],
    ],
};
