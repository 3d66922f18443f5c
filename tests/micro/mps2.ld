/* The MPS2 boards' memory as qemu models them (AN385/AN386/AN500): 4 MB of code memory at 0
   (the firmware's "flash": code, constants, the models) and 4 MB of data memory at 0x20000000
   ("RAM": data, bss, the stack). The sizes the closing note reports come from this layout's map. */
MEMORY
{
  FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 4M
  RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 4M
}
ENTRY(lmm_reset)
STACK_BYTES = 32K;

SECTIONS
{
  .text :
  {
    KEEP(*(.vectors))
    *(.text*)
    *(.rodata*)
    . = ALIGN(4);
  } > FLASH
  .ARM.exidx : { *(.ARM.exidx*) } > FLASH
  .init_array :
  {
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH
  /* The models and golden vectors (golden_data.S), apart so that the map shows their size. */
  .lmm_golden :
  {
    . = ALIGN(64);
    KEEP(*(.lmm_golden))
  } > FLASH
  .data :
  {
    . = ALIGN(4);
    __data_start = .;
    *(.data*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);
  .bss (NOLOAD) :
  {
    . = ALIGN(4);
    __bss_start = .;
    *(.bss*)
    *(COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > RAM
  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    __stack_bottom = .;
    . += STACK_BYTES;
    __stack_top = .;
  } > RAM
}
