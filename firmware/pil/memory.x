/* QEMU mps2-an386 (Cortex-M4): 4 MiB of code memory, 4 MiB of SRAM. The budgets (512 KiB of
   flash, 64 KiB of RAM) are checked on the measured sizes, not imposed here, so that an
   image over budget still runs and reports by how much. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
