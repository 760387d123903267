/* QEMU mps2-an500 (Cortex-M7): ZBT SSRAM1, 4 MiB at 0x0000_0000, serves as
 * flash; ZBT SSRAM2&3, 4 MiB at 0x2000_0000, as RAM. The board's full RAM
 * is declared so the example links whatever the detector's size; the
 * budget (issue 7: flash <= 128 KiB, RAM <= 512 KiB in all) is checked and
 * reported by budget.sh from the section sizes and the measured stack.
 *
 * FRAMES holds the test frames only. On a real board they do not exist (the
 * camera fills the RAM frame buffer by DMA), so they sit in their own region
 * and section, outside the flash figure. */
MEMORY
{
  FLASH  : ORIGIN = 0x00000000, LENGTH = 1M
  FRAMES : ORIGIN = 0x00100000, LENGTH = 3M
  RAM    : ORIGIN = 0x20000000, LENGTH = 4M
}

SECTIONS
{
  .goji_frames : ALIGN(4)
  {
    KEEP(*(.goji_frames .goji_frames.*));
  } > FRAMES
} INSERT AFTER .rodata;
