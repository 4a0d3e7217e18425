/* mps2-an500 (Cortex-M7) as QEMU 7.2 models it: 4 MiB at 0 (the vector table's place; QEMU
   holds it in RAM), 4 MiB of SRAM at 0x2000_0000. docs/target.md, "Facts for the Cortex-M7 port". */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM : ORIGIN = 0x20000000, LENGTH = 4M
}
