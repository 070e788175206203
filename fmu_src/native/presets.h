/* The bearing presets of ambex_model.presets.PRESETS, the first being the start values (61901, Table 2).
 * Written from the Python table with repr() (the same doubles), and the text of with_preset's error;
 * tests/test_defects.py checks that they have not drifted from it. */
#ifndef AMBEX_PRESETS_H
#define AMBEX_PRESETS_H

typedef struct {
    int number;
    int n_balls;
    double R, r, d_b, D, alpha, K_b, r_0, m_s, c_s, m_p, K_p, c_p;
} AmbexPreset;

static const AmbexPreset AMBEX_PRESETS[] = {
    {61901, 10, 0.01059, 0.00741, 0.00318, 0.018, 0.0, 2140000000.0, 3e-06, 1.2, 200.0, 2.0, 15000000.0, 3000.0},
    {6205, 9, 0.023489919999999997, 0.01554988, 0.007940039999999999, 0.0390398, 0.0, 9304076288.97335, 5e-06, 5.0, 400.0, 10.0, 100000000.0, 16000.0},
};
#define AMBEX_N_PRESETS ((int)(sizeof AMBEX_PRESETS / sizeof AMBEX_PRESETS[0]))
/* What presets.with_preset's error says is allowed for `bearing` */
#define AMBEX_PRESETS_ALLOWED \
    "61901 or 6205 (the presets: 61901 = 61901 (the paper, Table 2); 6205 = SKF 6205-2RS JEM (CWRU drive end))"

#endif
