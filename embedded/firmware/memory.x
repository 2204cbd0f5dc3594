/* QEMU's mps2-an386 (Arm MPS2 with the AN386 Cortex-M4 image): 4 MB of SSRAM1 at 0 for code,
   4 MB of SSRAM2/3 at 0x20000000 for data (QEMU hw/arm/mps2.c). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
