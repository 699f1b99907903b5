/* QEMU's mps2-an386 (Arm MPS2 with the AN386 Cortex-M4 image): 4 MiB of code memory at 0 and
   4 MiB of data memory at 0x20000000. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM : ORIGIN = 0x20000000, LENGTH = 4M
}
