# mk/socketcan.mk - SocketCAN for real: the leg nodes and the simulator on a Linux vcan bus,
# in a VM booted from the stock Debian 12 kernel (this host's kernel has no AF_CAN).
#   make test-socketcan   (part of make test; docs/socketcan.md)
# The kernel package is fetched by apt-get download into $(BUILD)/socketcan/kernel (cached,
# never installed); the VM's results land in $(BUILD)/socketcan/vm and the candump -L log of
# check 1 in $(BUILD)/socketcan/candump.log. Fails (never skips) when QEMU, busybox-static or
# the kernel cannot be had.
SOCKETCAN_DIR := $(BUILD)/socketcan
SOCKETCAN_VM  := tools/socketcan_vm

.PHONY: test-socketcan
TEST_EXTRA_TARGETS += test-socketcan
test-socketcan: $(call SETUP_STAMP,vm) setup host boot-host $(CAN_SOCKETCAN_BIN) $(CAN_CDEF)
	@t0=$$(date +%s); \
	bash $(SOCKETCAN_VM)/run_vm.sh $(SOCKETCAN_DIR) $(CURDIR) $(abspath $(BUILD)) && \
	SOCKETCAN_RESULTS=$(abspath $(SOCKETCAN_DIR))/vm WALKNET_BUILD=$(abspath $(BUILD)) PYTHONPATH=$(CURDIR)/host_sim \
	  $(VPY) -m pytest -q -p no:cacheprovider tests/socketcan/check_vm_results.py; \
	rc=$$?; echo "test-socketcan: $$(( $$(date +%s) - t0 )) s wall"; exit $$rc
