/* om_rng.c - xoshiro128** generator, uniform and normal deviates (ziggurat; polar method when
   built for size); see om_rng.h. */
#include "openmotion/om_rng.h"
#include "openmotion/om_math.h"

static uint32_t rotl(uint32_t x, int k) { return (x << k) | (x >> (32 - k)); }

/* SplitMix64 (Steele et al. 2014): its outputs are a bijection of a Weyl sequence, so two
   consecutive outputs are never both zero and the xoshiro state is never all-zero. One
   out-of-line copy in size builds (GCC peels the two-iteration loop even at -Os). */
static OM_SIZE_NOINLINE uint64_t splitmix64(uint64_t *z)
{
    uint64_t x;
    *z += 0x9E3779B97F4A7C15ull;
    x = *z;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

void om_rng_seed(om_rng *r, uint64_t seed)
{
    int i;
    uint64_t z = seed;
    for (i = 0; i < 2; i++) {
        uint64_t x = splitmix64(&z);
        r->s[2 * i] = (uint32_t)x;
        r->s[2 * i + 1] = (uint32_t)(x >> 32);
    }
}

uint32_t om_rng_u32(om_rng *r)
{
    /* xoshiro128** 1.1, Blackman & Vigna: scrambler (s1 * 5) <<< 7 * 9, linear engine below */
    uint32_t *s = r->s;
    uint32_t out = rotl(s[1] * 5u, 7) * 9u;
    uint32_t t = s[1] << 9;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 11);
    return out;
}

om_real om_rng_uniform(om_rng *r)
{
#if OM_REAL_IS_DOUBLE
    return (om_real)om_rng_u32(r) * OM_R(2.3283064365386963e-10); /* 2^-32 */
#else
    return (om_real)(om_rng_u32(r) >> 8) * OM_R(5.9604644775390625e-08); /* 2^-24 */
#endif
}

#if defined(__OPTIMIZE_SIZE__)
/* Built for size: Marsaglia & Bray's polar method (1964), exact, without the 516-byte ziggurat
   table and its 292 bytes of code (about 700 bytes of flash less on a Cortex-M4F). (u, v)
   uniform in the unit disc (acceptance pi/4, 2.55 draws per deviate on average), s = u^2 + v^2:
   u sqrt(-2 ln s / s) is N(0, 1) (the partner v sqrt(...) is not kept: no state beyond the
   generator's). Costs a log, a square root and a division per deviate: several times the
   ziggurat's average, and a different stream from the speed build's (same seed, same
   distribution). u and v have 24 random bits, symmetric about 0, never 0 or +-1. */
static om_real unit_sym(om_rng *r)
{
    return ((om_real)(int32_t)(om_rng_u32(r) >> 8) - OM_R(8388607.5)) * OM_R(1.1920928955078125e-07);
}

om_real om_rng_normal(om_rng *r)
{
    om_real u, v, s;
    do {
        u = unit_sym(r);
        v = unit_sym(r);
        s = u * u + v * v;
    } while (!(s < OM_R(1.0)));
    return u * om_sqrt(OM_R(-2.0) * om_log(s) / s);
}
#else
/* Ziggurat layer edges for 128 layers (Doornik 2005, ZIGNOR): X[0] = v / f(r) is the width of the
   base strip (rectangle plus tail, area v), X[1] = r = 3.442619855899, X[i+1] = f^-1(v / X[i] + f(X[i])),
   X[128] = 0, with f(x) = exp(-x^2 / 2) and v = 9.91256303526217e-3 the common layer area.
   Generated in double precision; 129 entries (516 bytes of flash in the float build). */
static const om_real ZIG_X[129] = {
    OM_R(3.7130862467425505), OM_R(3.4426198558990002), OM_R(3.2230849845811416), OM_R(3.0832288582168683),
    OM_R(2.9786962526477803), OM_R(2.8943440070215289), OM_R(2.8231253505489105), OM_R(2.7611693723871769),
    OM_R(2.7061135731218195), OM_R(2.6564064112613597), OM_R(2.6109722484318474), OM_R(2.5690336259249378),
    OM_R(2.5300096723888275), OM_R(2.4934545220953721), OM_R(2.4590181774118305), OM_R(2.4264206455337498),
    OM_R(2.3954342780110625), OM_R(2.3658713701176386), OM_R(2.3375752413392368), OM_R(2.310413683698763),
    OM_R(2.2842740596774718), OM_R(2.2590595738691985), OM_R(2.2346863955909795), OM_R(2.2110814088787034),
    OM_R(2.1881804320760492), OM_R(2.1659267937489219), OM_R(2.1442701823603953), OM_R(2.1231657086739766),
    OM_R(2.1025731351892385), OM_R(2.0824562379920168), OM_R(2.0627822745083084), OM_R(2.0435215366550676),
    OM_R(2.0246469733773855), OM_R(2.0061338699634721), OM_R(1.9879595741276199), OM_R(1.9701032608543265),
    OM_R(1.9525457295535567), OM_R(1.9352692282966228), OM_R(1.9182573008645099), OM_R(1.9014946531051511),
    OM_R(1.884967035707759), OM_R(1.8686611409944887), OM_R(1.8525645117280911), OM_R(1.836665460258446),
    OM_R(1.8209529965961255), OM_R(1.8054167642192285), OM_R(1.7900469825998586), OM_R(1.7748343955860695),
    OM_R(1.7597702248995934), OM_R(1.7448461281138004), OM_R(1.7300541605637305), OM_R(1.7153867407136676),
    OM_R(1.7008366185699169), OM_R(1.6863968467791681), OM_R(1.6720607540976009), OM_R(1.6578219209540241),
    OM_R(1.6436741568628686), OM_R(1.6296114794706347), OM_R(1.615628095043161), OM_R(1.6017183802213781),
    OM_R(1.5878768648905761), OM_R(1.5740982160230008), OM_R(1.5603772223661689), OM_R(1.5467087798599104),
    OM_R(1.5330878776740433), OM_R(1.5195095847659401), OM_R(1.5059690368632033), OM_R(1.492461423781354),
    OM_R(1.4789819769899242), OM_R(1.4655259573427108), OM_R(1.4520886428892246), OM_R(1.4386653166845635),
    OM_R(1.4252512545140601), OM_R(1.4118417124470577), OM_R(1.3984319141310053), OM_R(1.3850170377326518),
    OM_R(1.3715922024273426), OM_R(1.3581524543301435), OM_R(1.344692751753547), OM_R(1.3312079496656273),
    OM_R(1.3176927832094141), OM_R(1.3041418501286168), OM_R(1.2905495919261964), OM_R(1.2769102735601556),
    OM_R(1.2632179614546211), OM_R(1.2494664995730682), OM_R(1.2356494832633627), OM_R(1.2217602305399964),
    OM_R(1.2077917504159497), OM_R(1.1937367078331287), OM_R(1.1795873846639882), OM_R(1.1653356361647524),
    OM_R(1.1509728421488674), OM_R(1.1364898520131608), OM_R(1.1218769225825422), OM_R(1.107123647534036),
    OM_R(1.0922188769072774), OM_R(1.0771506248928957), OM_R(1.0619059636948243), OM_R(1.0464709007640454),
    OM_R(1.0308302360681956), OM_R(1.0149673952513305), OM_R(0.99886423349298359), OM_R(0.98250080351542901),
    OM_R(0.9658550794011499), OM_R(0.94890262551130644), OM_R(0.93161619661515083), OM_R(0.91396525102303228),
    OM_R(0.89591535258093769), OM_R(0.87742742911292337), OM_R(0.85845684319381321), OM_R(0.83895221429757738),
    OM_R(0.81885390670035729), OM_R(0.79809206064405691), OM_R(0.77658398789475991), OM_R(0.75423066445405562),
    OM_R(0.73091191064248884), OM_R(0.70647961133543646), OM_R(0.68074791866915463), OM_R(0.65347863873997525),
    OM_R(0.6243585973360507), OM_R(0.59296294247144832), OM_R(0.55869217840818519), OM_R(0.52065603876206057),
    OM_R(0.47743783729668982), OM_R(0.42654798635542351), OM_R(0.36287143109703196), OM_R(0.27232086481396467),
    OM_R(0.0),
};
#define ZIG_R OM_R(3.442619855899)

static om_real zig_f(om_real x) { return om_exp(OM_R(-0.5) * x * x); }

om_real om_rng_normal(om_rng *r)
{
    for (;;) {
        /* bits 8..31: u uniform in (-1, 1), symmetric, never 0 or +-1; bits 0..6: layer */
        uint32_t b = om_rng_u32(r);
        unsigned i = (unsigned)(b & 127u);
        om_real u = ((om_real)(int32_t)((b >> 8) & 0xFFFFFFu) - OM_R(8388607.5)) * OM_R(1.1920928955078125e-07);
        om_real x = u * ZIG_X[i];
        if (om_fabs(x) < ZIG_X[i + 1]) {
            return x; /* inside the layer's rectangle: 97.2 % of the calls */
        }
        if (i == 0) {
            /* tail beyond r (Marsaglia 1964): x = -ln(U1)/r, accept if -2 ln(U2) > x^2 */
            om_real xt, yt;
            do {
                xt = -om_log((om_real)((om_rng_u32(r) >> 8) + 1u) * OM_R(5.9604644775390625e-08)) / ZIG_R;
                yt = -om_log((om_real)((om_rng_u32(r) >> 8) + 1u) * OM_R(5.9604644775390625e-08));
            } while (yt + yt < xt * xt);
            return u < OM_R(0.0) ? -(ZIG_R + xt) : ZIG_R + xt;
        }
        /* wedge between the layer's rectangle and the curve */
        {
            om_real f0 = zig_f(ZIG_X[i]), f1 = zig_f(ZIG_X[i + 1]);
            if (f0 + om_rng_uniform(r) * (f1 - f0) < zig_f(x)) {
                return x;
            }
        }
    }
}

#endif

void om_rng_normal_n(om_rng *r, om_real *out, size_t n)
{
    size_t k;
    for (k = 0; k < n; k++) {
        out[k] = om_rng_normal(r);
    }
}
