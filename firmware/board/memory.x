/* STM32F405RG/VG (and the F407): 1 MiB of flash at 0x0800_0000, 128 KiB of contiguous SRAM
   (SRAM1 112 KiB + SRAM2 16 KiB) at 0x2000_0000 (RM0090 §2.3, Table 3 and Fig. 18). The 64 KiB
   core-coupled RAM at 0x1000_0000 is left unused. QEMU's netduinoplus2 maps the same. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
