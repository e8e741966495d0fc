/*
 * fixed.c - Q15.16 fixed-point arithmetic of the leg agent (see walknet/fixed.h).
 *
 * Not a network of the paper: the numeric substrate that every module (state net,
 * filters, kinematics of Fig 4b and the MMC net, coordination of Fig 5) computes on.
 * Formats: wn_q16_t is Q15.16 (value = raw / 65536); internal tables are Q30 (Q2.30)
 * so that interpolation adds far less than one Q16 LSB before the final rounding.
 * Angles are radians. Rounding: to nearest, ties away from zero; every result is
 * saturated to the int32 range. Measured worst errors (tests/firmware/test_fixed.c):
 * mul/div exact rounding (<= 0.5 LSB), sqrt <= 0.5 LSB, sin/cos <= 1 LSB,
 * atan2 <= 1 LSB, log2 <= 1 LSB.
 *
 * Cost notes (Cortex-M): the hot paths of the controller (mul, add, sin/cos, atan2 for
 * inputs below 1.0) use only 32x32->64 multiplies, shifts and at most two 32-bit
 * divides. wn_div and wn_atan2 with an argument of 1.0 or more use a 64-bit divide,
 * which is a library call on Cortex-M0/M3 (fine where rare); wn_div with |b| < 1.0
 * uses two 32-bit divides. wn_sqrt / wn_vnorm use Newton's integer square root with
 * 32-bit divides below 2^32 and a bit-by-bit one (no divide, 32 steps) above.
 */
#include "walknet/fixed.h"

/* sin(i * (pi/2) / 256) in Q30, i = 0..256 (round(sin * 2^30)) */
static const int32_t k_sin_q30[257] = {
    0, 6588356, 13176464, 19764076, 26350943, 32936819,
    39521455, 46104602, 52686014, 59265442, 65842639, 72417357,
    78989349, 85558366, 92124163, 98686491, 105245103, 111799753,
    118350194, 124896179, 131437462, 137973796, 144504935, 151030634,
    157550647, 164064728, 170572633, 177074115, 183568930, 190056834,
    196537583, 203010932, 209476638, 215934457, 222384147, 228825464,
    235258165, 241682010, 248096755, 254502159, 260897982, 267283981,
    273659918, 280025552, 286380643, 292724951, 299058239, 305380268,
    311690799, 317989595, 324276419, 330551034, 336813204, 343062693,
    349299266, 355522689, 361732726, 367929144, 374111709, 380280190,
    386434353, 392573967, 398698801, 404808624, 410903207, 416982319,
    423045732, 429093217, 435124548, 441139496, 447137835, 453119340,
    459083786, 465030947, 470960600, 476872522, 482766489, 488642281,
    494499676, 500338453, 506158392, 511959275, 517740883, 523502998,
    529245404, 534967884, 540670223, 546352205, 552013618, 557654248,
    563273883, 568872310, 574449320, 580004702, 585538248, 591049748,
    596538995, 602005783, 607449906, 612871159, 618269338, 623644239,
    628995660, 634323400, 639627258, 644907034, 650162530, 655393548,
    660599890, 665781362, 670937767, 676068911, 681174602, 686254647,
    691308855, 696337036, 701339000, 706314559, 711263525, 716185713,
    721080937, 725949013, 730789757, 735602987, 740388522, 745146182,
    749875788, 754577161, 759250125, 763894504, 768510122, 773096806,
    777654384, 782182683, 786681534, 791150767, 795590213, 799999706,
    804379079, 808728167, 813046808, 817334838, 821592095, 825818421,
    830013654, 834177638, 838310216, 842411232, 846480531, 850517961,
    854523370, 858496606, 862437520, 866345964, 870221790, 874064853,
    877875009, 881652112, 885396022, 889106597, 892783698, 896427186,
    900036924, 903612776, 907154608, 910662286, 914135678, 917574653,
    920979082, 924348837, 927683790, 930983817, 934248793, 937478595,
    940673101, 943832191, 946955747, 950043650, 953095785, 956112036,
    959092290, 962036435, 964944360, 967815955, 970651112, 973449725,
    976211688, 978936898, 981625251, 984276646, 986890984, 989468165,
    992008094, 994510675, 996975812, 999403415, 1001793390, 1004145648,
    1006460100, 1008736660, 1010975242, 1013175761, 1015338134, 1017462281,
    1019548121, 1021595575, 1023604567, 1025575020, 1027506862, 1029400018,
    1031254418, 1033069992, 1034846671, 1036584389, 1038283080, 1039942680,
    1041563127, 1043144360, 1044686319, 1046188946, 1047652185, 1049075980,
    1050460278, 1051805027, 1053110176, 1054375676, 1055601479, 1056787540,
    1057933813, 1059040255, 1060106826, 1061133483, 1062120190, 1063066909,
    1063973603, 1064840240, 1065666786, 1066453210, 1067199483, 1067905576,
    1068571464, 1069197120, 1069782521, 1070327646, 1070832474, 1071296985,
    1071721163, 1072104991, 1072448455, 1072751542, 1073014240, 1073236540,
    1073418433, 1073559913, 1073660973, 1073721611, 1073741824,
};

/* atan(i / 256) in Q30 rad, i = 0..256 */
static const int32_t k_atan_q30[257] = {
    0, 4194283, 8388437, 12582336, 16775851, 20968854,
    25161218, 29352814, 33543516, 37733196, 41921726, 46108981,
    50294833, 54479155, 58661822, 62842708, 67021687, 71198634,
    75373424, 79545932, 83716036, 87883610, 92048532, 96210679,
    100369930, 104526161, 108679253, 112829084, 116975536, 121118487,
    125257820, 129393416, 133525159, 137652930, 141776614, 145896097,
    150011262, 154121996, 158228185, 162329719, 166426484, 170518371,
    174605269, 178687069, 182763663, 186834944, 190900805, 194961140,
    199015846, 203064818, 207107953, 211145151, 215176309, 219201328,
    223220110, 227232556, 231238569, 235238055, 239230917, 243217063,
    247196400, 251168835, 255134279, 259092643, 263043837, 266987774,
    270924369, 274853536, 278775192, 282689253, 286595638, 290494267,
    294385059, 298267937, 302142824, 306009643, 309868320, 313718782,
    317560955, 321394768, 325220151, 329037035, 332845353, 336645037,
    340436023, 344218245, 347991640, 351756148, 355511705, 359258254,
    362995735, 366724092, 370443267, 374153206, 377853855, 381545162,
    385227074, 388899541, 392562515, 396215946, 399859787, 403493994,
    407118521, 410733324, 414338361, 417933591, 421518973, 425094468,
    428660037, 432215645, 435761254, 439296830, 442822340, 446337750,
    449843028, 453338145, 456823070, 460297774, 463762232, 467216414,
    470660297, 474093856, 477517067, 480929907, 484332355, 487724391,
    491105994, 494477146, 497837829, 501188027, 504527723, 507856902,
    511175551, 514483656, 517781204, 521068185, 524344587, 527610402,
    530865619, 534110231, 537344232, 540567613, 543780370, 546982499,
    550173994, 553354853, 556525073, 559684652, 562833591, 565971887,
    569099543, 572216558, 575322936, 578418678, 581503788, 584578271,
    587642129, 590695370, 593737999, 596770023, 599791448, 602802283,
    605802536, 608792216, 611771334, 614739898, 617697921, 620645413,
    623582386, 626508854, 629424828, 632330323, 635225352, 638109930,
    640984073, 643847795, 646701114, 649544044, 652376604, 655198810,
    658010682, 660812236, 663603492, 666384468, 669155185, 671915663,
    674665921, 677405981, 680135863, 682855589, 685565182, 688264663,
    690954054, 693633380, 696302662, 698961924, 701611191, 704250487,
    706879836, 709499262, 712108791, 714708448, 717298260, 719878250,
    722448447, 725008876, 727559563, 730100536, 732631822, 735153448,
    737665442, 740167831, 742660643, 745143906, 747617650, 750081902,
    752536690, 754982045, 757417995, 759844569, 762261796, 764669707,
    767068330, 769457696, 771837835, 774208776, 776570551, 778923188,
    781266719, 783601175, 785926586, 788242982, 790550395, 792848855,
    795138394, 797419043, 799690833, 801953796, 804207961, 806453363,
    808690030, 810917996, 813137292, 815347949, 817549999, 819743474,
    821928406, 824104826, 826272767, 828432260, 830583337, 832726030,
    834860371, 836986393, 839104126, 841213603, 843314857,
};

/* log2(1 + i / 256) in Q30, i = 0..256 */
static const int32_t k_log2_q30[257] = {
    0, 6039314, 12055174, 18047761, 24017256, 29963836,
    35887675, 41788947, 47667823, 53524472, 59359063, 65171760,
    70962728, 76732128, 82480119, 88206862, 93912511, 99597222,
    105261148, 110904440, 116527248, 122129721, 127712004, 133274244,
    138816582, 144339162, 149842124, 155325606, 160789745, 166234679,
    171660541, 177067464, 182455581, 187825021, 193175914, 198508388,
    203822568, 209118580, 214396548, 219656594, 224898839, 230123404,
    235330407, 240519966, 245692198, 250847218, 255985140, 261106077,
    266210141, 271297442, 276368092, 281422197, 286459867, 291481207,
    296486323, 301475319, 306448299, 311405366, 316346620, 321272163,
    326182095, 331076513, 335955515, 340819199, 345667660, 350500993,
    355319292, 360122651, 364911162, 369684916, 374444004, 379188517,
    383918542, 388634168, 393335482, 398022572, 402695523, 407354420,
    411999347, 416630388, 421247625, 425851141, 430441017, 435017334,
    439580170, 444129607, 448665721, 453188592, 457698295, 462194908,
    466678506, 471149164, 475606957, 480051959, 484484242, 488903880,
    493310944, 497705506, 502087636, 506457405, 510814882, 515160136,
    519493235, 523814248, 528123241, 532420281, 536705435, 540978767,
    545240343, 549490228, 553728485, 557955178, 562170370, 566374123,
    570566499, 574747559, 578917365, 583075977, 587223455, 591359858,
    595485245, 599599675, 603703206, 607795895, 611877800, 615948977,
    620009483, 624059373, 628098702, 632127527, 636145900, 640153876,
    644151509, 648138853, 652115959, 656082880, 660039669, 663986377,
    667923055, 671849754, 675766525, 679673418, 683570481, 687457766,
    691335320, 695203192, 699061430, 702910083, 706749198, 710578822,
    714399001, 718209783, 722011213, 725803337, 729586201, 733359850,
    737124328, 740879680, 744625951, 748363183, 752091421, 755810707,
    759521085, 763222597, 766915285, 770599192, 774274358, 777940826,
    781598637, 785247830, 788888448, 792520529, 796144114, 799759243,
    803365955, 806964289, 810554283, 814135978, 817709409, 821274617,
    824831638, 828380510, 831921271, 835453956, 838978604, 842495250,
    846003931, 849504683, 852997541, 856482542, 859959719, 863429109,
    866890747, 870344666, 873790901, 877229486, 880660455, 884083842,
    887499680, 890908003, 894308843, 897702233, 901088206, 904466794,
    907838029, 911201944, 914558569, 917907937, 921250079, 924585025,
    927912807, 931233456, 934547002, 937853475, 941152905, 944445323,
    947730758, 951009239, 954280797, 957545460, 960803257, 964054218,
    967298370, 970535742, 973766362, 976990259, 980207461, 983417995,
    986621888, 989819169, 993009864, 996194001, 999371606, 1002542707,
    1005707329, 1008865499, 1012017244, 1015162589, 1018301561, 1021434185,
    1024560487, 1027680492, 1030794226, 1033901713, 1037002979, 1040098049,
    1043186948, 1046269699, 1049346328, 1052416858, 1055481314, 1058539720,
    1061592099, 1064638476, 1067678873, 1070713315, 1073741824,
};

/* Phase of an angle in 1/2^32 turn: 2^16 / (2 pi) in Q18 (rounded). */
#define K_PHASE_Q18 ((uint64_t)2734261102u)
/* 2 pi in Q29 (Q16 with 13 extra bits), i.e. pi in Q30. */
#define K_TWO_PI_Q29 ((int64_t)3373259426)
#define K_PI_Q30 ((int64_t)3373259426)
#define K_HALF_PI_Q30 ((int64_t)1686629713)
#define K_QUARTER_PI_Q30 ((int64_t)843314857)

wn_q16_t wn_sat32(int64_t v)
{
    if (v > (int64_t)INT32_MAX) {
        return WN_Q16_MAX;
    }
    if (v < (int64_t)INT32_MIN) {
        return WN_Q16_MIN;
    }
    return (wn_q16_t)v;
}

/* Round v / 2^shift to nearest, ties away from zero (symmetric for both signs, which
 * an arithmetic shift of a negative number would not be). */
static int64_t round_shift(int64_t v, unsigned shift)
{
    const int64_t half = (int64_t)1 << (shift - 1u);
    if (v >= 0) {
        return (v + half) >> shift;
    }
    return -((-v + half) >> shift);
}

/* Sum and difference in 32 bits (wrapping unsigned arithmetic, no 64-bit helper): the
 * result overflowed exactly when its sign differs from the sign both operands share
 * (sum), or from the sign of a where the signs of a and b differ (difference). The
 * uint32 -> int32 conversion is modulo 2^32 in GCC (documented behaviour). */
wn_q16_t wn_add(wn_q16_t a, wn_q16_t b)
{
    const int32_t s = (int32_t)((uint32_t)a + (uint32_t)b);
    if (((a ^ s) & (b ^ s)) < 0) {
        return a < 0 ? WN_Q16_MIN : WN_Q16_MAX;
    }
    return s;
}

wn_q16_t wn_sub(wn_q16_t a, wn_q16_t b)
{
    const int32_t s = (int32_t)((uint32_t)a - (uint32_t)b);
    if (((a ^ b) & (a ^ s)) < 0) {
        return a < 0 ? WN_Q16_MIN : WN_Q16_MAX;
    }
    return s;
}
wn_q16_t wn_neg(wn_q16_t a) { return wn_sat32(-(int64_t)a); }
wn_q16_t wn_abs(wn_q16_t a) { return wn_sat32(a < 0 ? -(int64_t)a : (int64_t)a); }

wn_q16_t wn_mul(wn_q16_t a, wn_q16_t b)
{
    /* |a*b| <= 2^62: the 64-bit product never overflows. */
    return wn_sat32(round_shift((int64_t)a * (int64_t)b, 16u));
}

wn_q16_t wn_div(wn_q16_t a, wn_q16_t b)
{
    uint64_t num, den, q;
    int neg;
    if (b == 0) {
        return (a > 0) ? WN_Q16_MAX : ((a < 0) ? WN_Q16_MIN : 0);
    }
    neg = (a < 0) != (b < 0);
    num = (uint64_t)(a < 0 ? -(int64_t)a : (int64_t)a) << 16; /* <= 2^47 */
    den = (uint64_t)(b < 0 ? -(int64_t)b : (int64_t)b);
    num += den >> 1; /* round half up on the magnitude = ties away from 0 */
    if (den <= 0xFFFFu) {
        /* |b| < 1.0 (the usual case): num < 2^48 as two 16-bit digits of 32-bit
         * divides, exact (hardware UDIV on Cortex-M3, no 64-bit library call) */
        const uint32_t d = (uint32_t)den;
        const uint32_t hi = (uint32_t)(num >> 16);
        const uint32_t q1 = hi / d;
        const uint32_t r1 = hi - q1 * d; /* < 2^16 */
        q = ((uint64_t)q1 << 16) | (uint64_t)(((r1 << 16) | (uint32_t)(num & 0xFFFFu)) / d);
    } else {
        q = num / den;
    }
    if (q > ((uint64_t)1 << 32)) {
        q = (uint64_t)1 << 32; /* anything beyond saturates anyway; keeps the cast safe */
    }
    return wn_sat32(neg ? -(int64_t)q : (int64_t)q);
}

wn_q16_t wn_clamp(wn_q16_t x, wn_q16_t lo, wn_q16_t hi)
{
    if (x < lo) {
        return lo;
    }
    if (x > hi) {
        return hi;
    }
    return x;
}

wn_q16_t wn_min(wn_q16_t a, wn_q16_t b) { return a < b ? a : b; }
wn_q16_t wn_max(wn_q16_t a, wn_q16_t b) { return a > b ? a : b; }

/* floor(sqrt(n)) for n < 2^32 by Newton's iteration from above: x0 = 2^ceil(bits/2) >=
 * sqrt(n), x <- (x + n/x) / 2 decreases strictly until it reaches floor(sqrt(n)). About
 * five steps of one 32-bit divide each (hardware UDIV on Cortex-M3) instead of the 32
 * rounds of the digit-by-digit loop. No overflow: x <= 2^16 and n/x <= x. */
static uint32_t isqrt32_floor(uint32_t n)
{
    uint32_t x, y = n;
    unsigned bits = 1; /* bit length of n by binary search (no clz builtin needed) */
    if (n == 0u) {
        return 0;
    }
    if (y >= 0x10000u) {
        y >>= 16;
        bits += 16u;
    }
    if (y >= 0x100u) {
        y >>= 8;
        bits += 8u;
    }
    if (y >= 0x10u) {
        y >>= 4;
        bits += 4u;
    }
    if (y >= 0x4u) {
        y >>= 2;
        bits += 2u;
    }
    if (y >= 0x2u) {
        bits += 1u;
    }
    x = (uint32_t)1 << ((bits + 1u) / 2u);
    y = (x + n / x) >> 1;
    while (y < x) {
        x = y;
        /* x >= 1 here: every y is >= 1 (x = 1 gives (1 + n) / 2 with n >= 1, x >= 2 gives
         * at least x / 2), which the analyzer does not carry through the loop. */
        y = (x + n / x) >> 1; /* NOLINT(clang-analyzer-core.DivideZero) */
    }
    return x;
}

/* floor(sqrt(n)) digit by digit (no divide), then rounded to nearest:
 * (r + 1/2)^2 = r^2 + r + 1/4, so round up exactly when n - r^2 > r.
 * n < 2^32 (vector lengths below 1 m, the common case) takes the Newton path with
 * the same result. */
uint64_t wn_isqrt_u64(uint64_t n)
{
    uint64_t rem = n, res = 0, bit = (uint64_t)1 << 62;
    if (n <= 0xFFFFFFFFu) {
        const uint32_t n32 = (uint32_t)n;
        const uint32_t r = isqrt32_floor(n32);
        return (uint64_t)r + (uint64_t)(n32 - r * r > r); /* r * r <= n < 2^32 */
    }
    while (bit > rem) {
        bit >>= 2;
    }
    while (bit != 0u) {
        if (rem >= res + bit) {
            rem -= res + bit;
            res = (res >> 1) + bit;
        } else {
            res >>= 1;
        }
        bit >>= 2;
    }
    if (rem > res) {
        res++;
    }
    return res;
}

wn_q16_t wn_sqrt(wn_q16_t a)
{
    if (a <= 0) {
        return 0;
    }
    /* sqrt(raw / 2^16) * 2^16 = sqrt(raw * 2^16) */
    return wn_sat32((int64_t)wn_isqrt_u64((uint64_t)a << 16));
}

/* Angle (Q16 rad, any value) to phase in 1/2^32 turn, modulo one turn. Computed on the
 * magnitude so that sin(-x) = -sin(x) holds bit for bit. */
static uint32_t angle_to_phase(wn_q16_t angle)
{
    const uint64_t mag = (uint64_t)(angle < 0 ? -(int64_t)angle : (int64_t)angle);
    /* mag * K < 2^31 * 2^31.4: fits; rounding of the Q18 product. */
    const uint64_t ph = (mag * K_PHASE_Q18 + ((uint64_t)1 << 17)) >> 18;
    const uint32_t p = (uint32_t)(ph & 0xFFFFFFFFu); /* modulo one turn */
    return angle < 0 ? (uint32_t)(0u - p) : p;
}

/* sin of a phase (1/2^32 turn) in Q30. */
static int32_t sin_phase_q30(uint32_t phase)
{
    const uint32_t quadrant = phase >> 30;
    uint32_t p = phase & 0x3FFFFFFFu; /* position in the quarter, 2^30 = pi/2 */
    uint32_t idx, frac;
    int32_t v;
    if ((quadrant & 1u) != 0u) {
        p = 0x40000000u - p; /* sin(pi/2 + x) = sin(pi/2 - x) */
    }
    idx = p >> 22;
    frac = p & 0x3FFFFFu;
    if (idx >= 256u) {
        v = k_sin_q30[256];
    } else {
        const int64_t d = (int64_t)(k_sin_q30[idx + 1u] - k_sin_q30[idx]);
        v = k_sin_q30[idx] + (int32_t)((d * (int64_t)frac + ((int64_t)1 << 21)) >> 22);
    }
    return (quadrant >= 2u) ? -v : v;
}

wn_q16_t wn_sin(wn_q16_t angle)
{
    return (wn_q16_t)round_shift((int64_t)sin_phase_q30(angle_to_phase(angle)), 14u);
}

wn_q16_t wn_cos(wn_q16_t angle)
{
    return (wn_q16_t)round_shift((int64_t)sin_phase_q30(angle_to_phase(angle) + 0x40000000u), 14u);
}

wn_q16_t wn_wrap_angle(wn_q16_t angle)
{
    /* Through the phase: exact for angles already in range, and the error of 2 pi in
     * Q16 (0.033 LSB) does not accumulate over many turns. The output is
     * [-WN_Q16_PI, WN_Q16_PI] in raw units, which is (-pi, pi] in value because
     * WN_Q16_PI is pi rounded down (raw -205887 is -3.141586 > -pi). */
    const uint32_t p = angle_to_phase(angle);
    const int64_t s = (p >= 0x80000000u) ? (int64_t)p - ((int64_t)1 << 32) : (int64_t)p;
    /* s * 2 pi / 2^32 in Q16 = s * K_TWO_PI_Q29 / 2^45; |s * K| < 2^31 * 2^31.7 fits. */
    return (wn_q16_t)round_shift(s * K_TWO_PI_Q29, 45u);
}

/* atan(t) in Q30 for t = t32 / 2^32 in [0, 1]: table and linear interpolation. */
static int64_t atan_unit_q30(uint64_t t32)
{
    const uint32_t idx = (uint32_t)(t32 >> 24);
    const uint32_t frac = (uint32_t)(t32 & 0xFFFFFFu);
    int64_t d;
    if (idx >= 256u) {
        return (int64_t)k_atan_q30[256];
    }
    d = (int64_t)(k_atan_q30[idx + 1u] - k_atan_q30[idx]);
    return (int64_t)k_atan_q30[idx] + ((d * (int64_t)frac + ((int64_t)1 << 23)) >> 24);
}

wn_q16_t wn_atan2(wn_q16_t y, wn_q16_t x)
{
    uint32_t ax = (uint32_t)(x < 0 ? -(int64_t)x : (int64_t)x);
    uint32_t ay = (uint32_t)(y < 0 ? -(int64_t)y : (int64_t)y);
    uint32_t hi, lo;
    uint64_t t32;
    int64_t a;
    int swapped = 0;
    if (ax == 0u && ay == 0u) {
        return 0;
    }
    if (ay > ax) { /* reduce to the first octant: t = lo / hi in [0, 1] */
        swapped = 1;
        hi = ay;
        lo = ax;
    } else {
        hi = ax;
        lo = ay;
    }
    if (hi < 0x10000u) {
        /* Two 32-bit divides give floor(lo * 2^32 / hi) exactly (hardware on M3). */
        const uint32_t n1 = lo << 16;
        const uint32_t q1 = n1 / hi;
        const uint32_t r1 = n1 - q1 * hi;
        t32 = ((uint64_t)q1 << 16) | (uint64_t)((r1 << 16) / hi);
    } else {
        t32 = ((uint64_t)lo << 32) / (uint64_t)hi; /* rare: |input| >= 1.0 */
    }
    a = atan_unit_q30(t32);
    if (swapped) {
        a = K_HALF_PI_Q30 - a;
    }
    if (x < 0) {
        a = K_PI_Q30 - a;
    }
    if (y < 0) {
        a = -a;
    }
    return (wn_q16_t)round_shift(a, 14u);
}

wn_q16_t wn_log2(wn_q16_t a)
{
    uint32_t m;
    int n = 30;
    uint32_t idx, frac;
    int64_t f, r;
    if (a <= 0) {
        return WN_Q16_MIN;
    }
    m = (uint32_t)a;
    while ((m & 0x40000000u) == 0u) { /* normalise the mantissa to [1, 2) in Q30 */
        m <<= 1;
        n--;
    }
    /* a = m / 2^30 * 2^(n - 16) */
    idx = (m >> 22) & 0xFFu;
    frac = m & 0x3FFFFFu;
    f = (int64_t)k_log2_q30[idx] +
        ((((int64_t)(k_log2_q30[idx + 1u] - k_log2_q30[idx])) * (int64_t)frac +
          ((int64_t)1 << 21)) >> 22);
    r = (int64_t)(n - 16) * ((int64_t)1 << 30) + f;
    return (wn_q16_t)round_shift(r, 14u);
}

wn_vec2_t wn_vadd(wn_vec2_t a, wn_vec2_t b)
{
    wn_vec2_t r;
    r.x = wn_add(a.x, b.x);
    r.z = wn_add(a.z, b.z);
    return r;
}

wn_vec2_t wn_vsub(wn_vec2_t a, wn_vec2_t b)
{
    wn_vec2_t r;
    r.x = wn_sub(a.x, b.x);
    r.z = wn_sub(a.z, b.z);
    return r;
}

wn_vec2_t wn_vscale(wn_vec2_t a, wn_q16_t s)
{
    wn_vec2_t r;
    r.x = wn_mul(a.x, s);
    r.z = wn_mul(a.z, s);
    return r;
}

wn_q16_t wn_vnorm(wn_vec2_t a)
{
    /* raw |a| = sqrt(x^2 + z^2) in raw units; the sum is <= 2^63, exact in uint64. */
    const uint64_t x2 = (uint64_t)((int64_t)a.x * (int64_t)a.x);
    const uint64_t z2 = (uint64_t)((int64_t)a.z * (int64_t)a.z);
    const uint64_t r = wn_isqrt_u64(x2 + z2);
    return r > (uint64_t)INT32_MAX ? WN_Q16_MAX : (wn_q16_t)r;
}
