/*
 * port/stm32f103/board_config.h - the config page: what makes one application image
 * leg L1 .. R3 (docs/boards.md, "One image, six legs").
 *
 * The page is the last 1 KB flash page of the STM32F103CB (0x0801FC00, RM0008 3.3.3:
 * medium-density devices, 128 pages of 1 KB). It starts with one wn_board_config_t; the
 * rest of the page stays erased (0xFF). This header is the ONE definition of the layout:
 * tools/leg_config.py (which writes the page) and the board emulator read it through cffi
 * (preprocessed with WN_BOARD_CONFIG_CFFI defined), never a copy of the offsets.
 *
 * Layout rules, so that the Cortex-M3 build, the host build and cffi agree byte for byte:
 * fixed-width fields only, every field on its natural alignment, explicit reserved bytes
 * instead of compiler padding, little-endian (both Cortex-M3 and x86), size checked below.
 *
 * Calibration of one joint (calib.h does the arithmetic, Q formats as named):
 *   ADC counts -> joint angle:  q = adc_centre_rad + (counts - adc_centre_counts) * adc_rad_per_count
 *       (counts outside [adc_min_counts, adc_max_counts] are no valid reading: a broken
 *        wire or a potentiometer at its end stop reads near 0 or 4095)
 *   joint angle -> pulse width: us = pulse_centre_us + direction * (q - pulse_centre_rad) * pulse_us_per_rad
 *       clipped to [pulse_min_us, pulse_max_us]
 * The CRC32 (IEEE 802.3, = Python zlib.crc32, crc32.h) covers every byte before crc32.
 */
#ifndef WN_BOARD_CONFIG_H
#define WN_BOARD_CONFIG_H

#ifndef WN_BOARD_CONFIG_CFFI
#include <stdint.h>
#endif

/* Constants as an enum so that cffi (ABI mode) sees them too. */
enum wn_board_config_const {
    WN_BOARD_CONFIG_MAGIC = 0x46434E57,    /* bytes 'W' 'N' 'C' 'F' in flash order */
    WN_BOARD_CONFIG_VERSION = 1,           /* format version of this layout */
    WN_BOARD_CONFIG_ADDR = 0x0801FC00,     /* last page of the 128 KB flash */
    WN_BOARD_CONFIG_PAGE_SIZE = 1024,      /* RM0008 3.3.3: 1 KB pages (medium density) */
    WN_BOARD_CAL_JOINTS = 3,               /* = WN_JOINTS (alpha, beta, gamma; calib.c checks) */
    WN_BOARD_ADC_MAX_COUNTS = 4095,        /* 12-bit ADC1 */
    WN_BOARD_PULSE_MIN_US = 400,           /* sane limits of a hobby servo pulse: a page */
    WN_BOARD_PULSE_MAX_US = 2600           /* outside them is rejected as BAD_CALIBRATION */
};

/* Result of the page check (also the CONFIG_STATUS signal of BOARD_DIAGNOSTICS in the DBC). */
typedef enum {
    WN_BOARD_CONFIG_OK = 0,
    WN_BOARD_CONFIG_MISSING = 1,         /* magic word erased (0xFFFFFFFF): never written */
    WN_BOARD_CONFIG_BAD_MAGIC = 2,       /* something else than a config page */
    WN_BOARD_CONFIG_BAD_VERSION = 3,     /* a layout this firmware does not know (or size differs) */
    WN_BOARD_CONFIG_BAD_CRC = 4,         /* corrupt */
    WN_BOARD_CONFIG_BAD_LEG = 5,         /* leg not 0..5 or node_id != leg + 1 */
    WN_BOARD_CONFIG_BAD_CALIBRATION = 6  /* a joint's numbers are inconsistent (see board_config.c) */
} wn_board_config_status_t;

/* Calibration of one joint: 32 bytes. */
typedef struct {
    int32_t adc_centre_rad;     /* Q16 rad: joint angle at adc_centre_counts */
    int32_t adc_rad_per_count;  /* Q28 rad per ADC count, signed (sign = potentiometer direction) */
    int32_t pulse_centre_rad;   /* Q16 rad: joint angle at pulse_centre_us */
    int32_t pulse_us_per_rad;   /* Q16 us per rad, > 0 */
    uint16_t adc_centre_counts; /* 0..4095 */
    uint16_t adc_min_counts;    /* lowest valid reading */
    uint16_t adc_max_counts;    /* highest valid reading */
    uint16_t pulse_centre_us;   /* us */
    uint16_t pulse_min_us;      /* us, the servo's (or the joint's) end stop */
    uint16_t pulse_max_us;      /* us */
    int8_t direction;           /* +1 or -1: sense of the servo against the joint angle */
    uint8_t reserved[3];        /* 0 */
} wn_board_joint_cal_t;

/* The page header: 112 bytes. */
typedef struct {
    uint32_t magic;                               /* WN_BOARD_CONFIG_MAGIC */
    uint16_t version;                             /* WN_BOARD_CONFIG_VERSION */
    uint16_t size;                                /* sizeof(wn_board_config_t) */
    uint8_t leg;                                  /* wn_leg_id_t: L1 L2 L3 R1 R2 R3 = 0..5 */
    uint8_t node_id;                              /* CAN node id = leg + 1 (node.h), checked */
    uint8_t reserved[2];                          /* 0 */
    wn_board_joint_cal_t joint[WN_BOARD_CAL_JOINTS];
    uint32_t crc32;                               /* over every byte before this field */
} wn_board_config_t;

#ifndef WN_BOARD_CONFIG_CFFI
/* The layout is fixed: a compiler that pads differently fails here, not on the robot. */
typedef char wn_board_joint_cal_size_check[(sizeof(wn_board_joint_cal_t) == 32u) ? 1 : -1];
typedef char wn_board_config_size_check[(sizeof(wn_board_config_t) == 112u) ? 1 : -1];
#endif

/* Check a config page (len bytes at page, at least sizeof(wn_board_config_t)), in this
 * order: magic (MISSING if erased), version and size, CRC32, leg, calibration. Only a page
 * that returns WN_BOARD_CONFIG_OK may be used; *out (may be 0) receives a copy then. */
wn_board_config_status_t wn_board_config_check(const uint8_t *page, uint32_t len, wn_board_config_t *out);

#endif /* WN_BOARD_CONFIG_H */
