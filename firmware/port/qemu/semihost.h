/*
 * port/qemu/semihost.h - the two Arm semihosting calls the QEMU images need.
 *
 * Semihosting (Arm "Semihosting for AArch32", BKPT 0xAB on M-profile) lets an image
 * under `qemu-system-arm -semihosting-config enable=on,target=native` print text and
 * end QEMU with an exit code. We issue the calls ourselves instead of linking
 * newlib's rdimon: its printf/stdio pulls in malloc and soft-float code, and the
 * images must stay free of both (tools/check_nofloat.sh). Integers and bytes only.
 */
#ifndef WALKNET_PORT_SEMIHOST_H
#define WALKNET_PORT_SEMIHOST_H

/* Write a NUL-terminated string to the semihosting console (SYS_WRITE0). */
void wn_semihost_write0(const char *s);
/* End the simulation; code becomes QEMU's exit status (SYS_EXIT_EXTENDED). */
void wn_semihost_exit(int code) __attribute__((noreturn));

#endif
