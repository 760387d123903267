/* QEMU mps2-an500 (Cortex-M7): ZBT SSRAM1 4 MiB at 0x0000_0000 (code, as
 * flash), ZBT SSRAM2&3 4 MiB at 0x2000_0000 (data). The regions below are
 * deliberately smaller than the board: they are the budget of an
 * STM32H7-class part (issue 7: flash ≤ 128 KiB, RAM ≤ 512 KiB in all), so a
 * build that outgrows them fails to link instead of passing silently.
 *
 * FRAMES holds the test frames only. On a real board they do not exist (the
 * camera fills the RAM frame buffer by DMA), so they sit in their own region
 * outside the flash budget. */
MEMORY
{
  FLASH  : ORIGIN = 0x00000000, LENGTH = 128K
  FRAMES : ORIGIN = 0x00100000, LENGTH = 3M
  RAM    : ORIGIN = 0x20000000, LENGTH = 512K
}

SECTIONS
{
  .goji_frames : ALIGN(4)
  {
    KEEP(*(.goji_frames .goji_frames.*));
  } > FRAMES
} INSERT AFTER .rodata;
