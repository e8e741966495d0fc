/*
 * port/stm32f103/leg_io.c - GPIO, TIM4 PWM, ADC1 of the leg (leg_io.h), RM0008 ch. 9, 11, 15.
 */
#include "leg_io.h"
#include "pins.h"
#include "stm32f103.h"

#define WN_ADC_POLLS 10000u /* a conversion takes 21 us (252 ADC cycles at 12 MHz) */

static const uint32_t gpio_base[3] = {GPIOA_BASE, GPIOB_BASE, GPIOC_BASE};
#define PIN_BASE(name) gpio_base[WN_PIN_##name##_PORT]

/* Set the CNF/MODE nibble of one pin (9.2.1, 9.2.2). */
static void pin_mode(uint32_t base, unsigned pin, uint32_t mode)
{
    volatile uint32_t *cr = (pin < 8u) ? &GPIO_CRL(base) : &GPIO_CRH(base);
    const unsigned shift = 4u * (pin & 7u);
    *cr = (*cr & ~(0xFu << shift)) | mode << shift;
}

static const uint8_t adc_channel[WN_JOINTS] = {
    WN_ADC_CHANNEL_OF_PA(WN_PIN_POT_ALPHA), WN_ADC_CHANNEL_OF_PA(WN_PIN_POT_BETA),
    WN_ADC_CHANNEL_OF_PA(WN_PIN_POT_GAMMA)};

typedef char wn_pots_on_port_a[(WN_PIN_POT_ALPHA_PORT == WN_PIN_PORT_A && WN_PIN_POT_BETA_PORT == WN_PIN_PORT_A &&
                                WN_PIN_POT_GAMMA_PORT == WN_PIN_PORT_A) ? 1 : -1];
typedef char wn_servos_on_tim4[(WN_PIN_SERVO_ALPHA == 6 && WN_PIN_SERVO_BETA == 7 && WN_PIN_SERVO_GAMMA == 8 &&
                                WN_PIN_SERVO_ALPHA_PORT == WN_PIN_PORT_B) ? 1 : -1]; /* TIM4_CH1..3 = PB6..8 */

static int wait_clear(const volatile uint32_t *reg, uint32_t mask)
{
    uint32_t n;
    for (n = 0u; n < WN_ADC_POLLS; ++n) {
        if ((*reg & mask) == 0u) {
            return 0;
        }
    }
    return -1;
}

void wn_leg_io_init(void)
{
    uint32_t i;
    RCC_APB2ENR |= RCC_APB2ENR_IOPAEN | RCC_APB2ENR_IOPBEN | RCC_APB2ENR_IOPCEN | RCC_APB2ENR_AFIOEN |
                   RCC_APB2ENR_ADC1EN;
    RCC_APB1ENR |= RCC_APB1ENR_TIM4EN;

    /* LED first, off (active low). */
    GPIO_BSRR(PIN_BASE(LED)) = 1u << WN_PIN_LED;
    pin_mode(PIN_BASE(LED), WN_PIN_LED, GPIO_MODE_OUTPUT_PP_2MHZ);
    /* Foot switch: input with pull-up (ODR = 1 selects pull-up, 9.1.1). */
    GPIO_BSRR(PIN_BASE(FOOT_SWITCH)) = 1u << WN_PIN_FOOT_SWITCH;
    pin_mode(PIN_BASE(FOOT_SWITCH), WN_PIN_FOOT_SWITCH, GPIO_MODE_INPUT_PULL);
    /* Potentiometers: analog inputs. */
    pin_mode(PIN_BASE(POT_ALPHA), WN_PIN_POT_ALPHA, GPIO_MODE_INPUT_ANALOG);
    pin_mode(PIN_BASE(POT_BETA), WN_PIN_POT_BETA, GPIO_MODE_INPUT_ANALOG);
    pin_mode(PIN_BASE(POT_GAMMA), WN_PIN_POT_GAMMA, GPIO_MODE_INPUT_ANALOG);

    /* TIM4: 72 MHz / (71 + 1) = 1 MHz count, ARR 19999: a 20 ms (50 Hz) servo frame, CCRx =
     * pulse in us. PWM mode 1 with preload, so a new width starts with the next frame.
     * CCR = 0 keeps the output low: no pulses. */
    TIM4_PSC = 71u;
    TIM4_ARR = 19999u;
    TIM4_CCR1 = 0u;
    TIM4_CCR2 = 0u;
    TIM4_CCR3 = 0u;
    TIM4_CCMR1 = TIM_CCMR_OC1M_PWM1 | TIM_CCMR_OC1PE | TIM_CCMR_OC2M_PWM1 | TIM_CCMR_OC2PE;
    TIM4_CCMR2 = TIM_CCMR_OC1M_PWM1 | TIM_CCMR_OC1PE; /* channel 3 uses the CH1 bits of CCMR2 */
    TIM4_CCER = TIM_CCER_CC1E | TIM_CCER_CC2E | TIM_CCER_CC3E;
    TIM4_EGR = TIM_EGR_UG; /* load PSC and the preloaded registers */
    TIM4_CR1 = TIM_CR1_ARPE | TIM_CR1_CEN;
    pin_mode(PIN_BASE(SERVO_ALPHA), WN_PIN_SERVO_ALPHA, GPIO_MODE_AF_PP_2MHZ);
    pin_mode(PIN_BASE(SERVO_BETA), WN_PIN_SERVO_BETA, GPIO_MODE_AF_PP_2MHZ);
    pin_mode(PIN_BASE(SERVO_GAMMA), WN_PIN_SERVO_GAMMA, GPIO_MODE_AF_PP_2MHZ);

    /* ADC1 (11.3): one regular conversion (L = 0), started by SWSTART, 239.5 cycles of
     * sampling on the three channels. Power on, wait > 2 ADC clocks, calibrate (11.4). */
    ADC1_CR1 = 0u;
    ADC1_SQR1 = 0u;
    ADC1_SMPR2 = ADC_SMP_239_5 << (3u * adc_channel[0]) | ADC_SMP_239_5 << (3u * adc_channel[1]) |
                 ADC_SMP_239_5 << (3u * adc_channel[2]);
    ADC1_CR2 = ADC_CR2_ADON | ADC_CR2_EXTTRIG | ADC_CR2_EXTSEL_SWSTART;
    for (i = 0u; i < 16u; ++i) {
        (void)ADC1_SR; /* tSTAB: 1 us (a read is a few APB2 cycles) */
    }
    ADC1_CR2 |= ADC_CR2_RSTCAL;
    (void)wait_clear(&ADC1_CR2, ADC_CR2_RSTCAL);
    ADC1_CR2 |= ADC_CR2_CAL;
    (void)wait_clear(&ADC1_CR2, ADC_CR2_CAL);
}

void wn_leg_io_read_adc(uint16_t counts[WN_JOINTS])
{
    int j;
    for (j = 0; j < WN_JOINTS; ++j) {
        uint32_t n;
        ADC1_SQR3 = adc_channel[j];
        ADC1_CR2 |= ADC_CR2_SWSTART;
        counts[j] = 0xFFFFu;
        for (n = 0u; n < WN_ADC_POLLS; ++n) {
            if (ADC1_SR & ADC_SR_EOC) {
                counts[j] = (uint16_t)(ADC1_DR & 0x0FFFu); /* reading DR clears EOC */
                break;
            }
        }
    }
}

uint8_t wn_leg_io_switch_raw(void)
{
    return (uint8_t)((GPIO_IDR(PIN_BASE(FOOT_SWITCH)) & (1u << WN_PIN_FOOT_SWITCH)) ? 0u : 1u);
}

void wn_leg_io_set_pulses(const uint16_t pulse_us[WN_JOINTS])
{
    TIM4_CCR1 = pulse_us[0];
    TIM4_CCR2 = pulse_us[1];
    TIM4_CCR3 = pulse_us[2];
}

void wn_leg_io_servos_off(void)
{
    TIM4_CCR1 = 0u;
    TIM4_CCR2 = 0u;
    TIM4_CCR3 = 0u;
}

void wn_leg_io_led(int on)
{
    if (on) {
        GPIO_BRR(PIN_BASE(LED)) = 1u << WN_PIN_LED;
    } else {
        GPIO_BSRR(PIN_BASE(LED)) = 1u << WN_PIN_LED;
    }
}
